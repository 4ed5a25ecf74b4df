"""The runner's frame burst: the simulated side of a frame's main-loop passes (plant and IMU
chips) in one compiled call.  Above both ``fcsim.plant`` and ``fcsim.sensors`` in the layering:
it drives the plant's kernels and writes the chips' register files."""
