"""scenarios.point_signals: the wheel-signal NPZ keeps times and arc lengths exactly and Q, Y, Y/Q as their
float32 roundings (half the file), read back as float64."""

import numpy as np

from scenarios.point_signals import WheelSignals, load_wheel_signals, save_wheel_signals


def test_wheel_signals_round_trip(tmp_path):
    rng = np.random.default_rng(2)
    n = 50
    sig = WheelSignals(np.arange(n) * 1e-3 + 0.1, 165.0 + rng.random((n, 4)), 6e4 + 1e3 * rng.normal(size=(n, 8)),
                       1e3 * rng.normal(size=(n, 8)), 0.1 * rng.normal(size=(n, 8)))
    back = load_wheel_signals(save_wheel_signals(tmp_path / "w.npz", sig))
    assert back.t.tobytes() == sig.t.tobytes() and back.s_ws.tobytes() == sig.s_ws.tobytes()
    for name in ("Q", "Y", "YQ"):
        got, want = getattr(back, name), getattr(sig, name)
        assert got.dtype == np.float64
        np.testing.assert_array_equal(got, want.astype(np.float32).astype(float))
        assert np.abs(got - want).max() <= 6e-8 * np.abs(want).max()
