"""``fcsim mission``: a scripted ground station (mission TOML → MAVLink → assertions).

``spec`` parses and validates the mission file, ``client`` is the pymavlink
GCS link (lockstep or real time), ``steps`` executes the actions,
``assertions`` evaluates telemetry conditions and ``runner`` ties them into
a run with a JSON summary.
"""
