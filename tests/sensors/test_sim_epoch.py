"""The sensor side's epoch moves on every change the frame burst's stamp rests on, and only then."""
from fcsim.sensors.sim_epoch import SENSOR_EPOCH


def _moves(action) -> bool:
    before = SENSOR_EPOCH.value
    action()
    return SENSOR_EPOCH.value != before


def test_the_bus_the_periodic_bursts_and_the_board_move_the_epoch(quiet_board):
    bus, board = quiet_board
    h = bus.register_periodic(0x53, 0x32, 6)
    assert _moves(lambda: bus.register_periodic(0x68, 0x1D, 6))          # a registration
    assert _moves(lambda: bus.set_nack(0x53, True))                      # who answers
    assert _moves(lambda: bus.set_nack(0x53, False))
    assert _moves(lambda: bus.detach(0x1E))
    assert _moves(lambda: setattr(h, "active", False))                   # the passes read
    assert not _moves(lambda: setattr(h, "active", False))               # (no change: no move)
    assert _moves(lambda: setattr(h, "active", True))
    assert _moves(lambda: setattr(board, "reference", True))
    assert _moves(lambda: setattr(board, "reference", False))
    # reads, serves and the chips' sampling do not move it
    bus.read(0x53, 0x32, 6)
    assert not _moves(lambda: bus.read(0x53, 0x32, 6))
    assert not _moves(lambda: bus.serve_periodic(h, bytes(12), 2, bus.periodic_slice(h)))
    assert not _moves(lambda: board.update(1000, (0.0, 0.0, -9.8), (0.0, 0.0, 0.0), (0.2, 0.0, 0.4)))
