"""Standard one-sided PSDs of track irregularities and their synthesis by the spectral (random phase) method.

All spectra are one-sided in the spatial angular frequency Omega (rad/m): the variance of a channel is
integral_0^inf S(Omega) dOmega, S in m^2/(rad/m).

FRA classes 1-6 (US Federal Railroad Administration; N. Hamid & T.L. Yang, "Analytical descriptions of track
geometry variations", DOT/FRA/ORD-81/06, 1981; tabulated in V.K. Garg & R.V. Dukkipati, *Dynamics of Railway
Vehicle Systems*, Academic Press 1984, ch. 11), with k = 0.25 and A in cm^2 rad/m (converted here to m^2 rad/m)::

    S_v(Omega) = k A_v Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))            vertical profile
    S_a(Omega) = k A_a Omega_c^2 / (Omega^2 (Omega^2 + Omega_c^2))            alignment
    S_c(Omega) = S_g(Omega) = 4 k A_v Omega_c^2 / ((Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))
                                                                              cross-level, gauge
    class   A_v     A_a     Omega_s  Omega_c
      1    1.2107  3.3634  0.6046   0.8245
      2    1.0181  1.2107  0.9308   0.8245
      3    0.6816  0.4128  0.8520   0.8245
      4    0.5376  0.3027  1.1312   0.8245
      5    0.2095  0.0762  0.8209   0.8245
      6    0.0339  0.0339  0.4380   0.8245

(The A_v column and Omega_c agree with several public implementations; A_a and Omega_s are the standard table as
reproduced in the literature above, not cross-checked against a second machine-readable source here.)

ERRI/DB low- and high-disturbance spectra (ORE B176, "Bogies with steered or steering wheelsets", Report 1,
Utrecht 1989; e.g. W. Zhai, *Vehicle-Track Coupled Dynamics*, Springer 2020, sect. 2.3), A in m rad::

    S_v = A_v Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))
    S_a = A_a Omega_c^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2))
    S_c = (A_v / b^2) Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))
    S_g = A_g Omega_c^2 Omega^2 / ((Omega^2 + Omega_r^2)(Omega^2 + Omega_c^2)(Omega^2 + Omega_s^2))
    Omega_c = 0.8246, Omega_r = 0.0206, Omega_s = 0.4380 rad/m, b = 0.75 m
    low:  A_v = 4.032e-7, A_a = 2.119e-7, A_g = 5.32e-8;   high: A_v = 1.080e-6, A_a = 6.125e-7, A_g = 1.032e-7

ERRI's S_c is the spectrum of the cant *angle* (rad^2/(rad/m)); :func:`psd` returns the cross-level *height* over
the base 2b = 1.5 m, (2b)^2 S_c, like FRA's S_c. :func:`track_fe.geometry.irregularities.synthetic_irregularities`
converts that height to the rail distance D of the track (dh = h_1.5 D / 1.5) so that dphi = asin(dh/D) keeps the
spectrum's angle.
"""

from __future__ import annotations

import math

import numpy as np

from railcore.strict import ConfigError

__all__ = ["FRA_TABLE", "ERRI", "SPECTRA", "CHANNEL_NAMES", "psd", "synthesize"]

#: FRA class -> (A_v, A_a, Omega_s, Omega_c) with A in cm^2 rad/m, Omega in rad/m
FRA_TABLE = {
    1: (1.2107, 3.3634, 0.6046, 0.8245),
    2: (1.0181, 1.2107, 0.9308, 0.8245),
    3: (0.6816, 0.4128, 0.8520, 0.8245),
    4: (0.5376, 0.3027, 1.1312, 0.8245),
    5: (0.2095, 0.0762, 0.8209, 0.8245),
    6: (0.0339, 0.0339, 0.4380, 0.8245),
}
FRA_K = 0.25
#: ERRI/DB level -> (A_v, A_a, A_g) in m rad
ERRI = {"low": (4.032e-7, 2.119e-7, 5.32e-8), "high": (1.080e-6, 6.125e-7, 1.032e-7)}
ERRI_OMEGA_C, ERRI_OMEGA_R, ERRI_OMEGA_S, ERRI_B = 0.8246, 0.0206, 0.4380, 0.75
SPECTRA = tuple(f"FRA{i}" for i in range(1, 7)) + ("ERRI-low", "ERRI-high")
CHANNEL_NAMES = ("vertical", "alignment", "cross_level", "gauge")


def psd(spectrum: str, channel: str, omega) -> np.ndarray:
    """One-sided PSD S(Omega) in m^2/(rad/m) of ``channel`` for ``spectrum`` ("FRA1".."FRA6", "ERRI-low",
    "ERRI-high") at Omega (rad/m, > 0). cross_level is the height over a 1.5 m base (see module docstring)."""
    if channel not in CHANNEL_NAMES:
        raise ConfigError(f"PSD channel {channel!r} must be one of {CHANNEL_NAMES}.")
    w2 = np.asarray(omega, dtype=float) ** 2
    if spectrum.startswith("FRA") and spectrum[3:].isdigit() and int(spectrum[3:]) in FRA_TABLE:
        Av, Aa, Os, Oc = FRA_TABLE[int(spectrum[3:])]
        cm2 = 1e-4  # cm^2 -> m^2
        if channel == "vertical":
            return cm2 * FRA_K * Av * Oc**2 / (w2 * (w2 + Oc**2))
        if channel == "alignment":
            return cm2 * FRA_K * Aa * Oc**2 / (w2 * (w2 + Oc**2))
        return cm2 * 4 * FRA_K * Av * Oc**2 / ((w2 + Oc**2) * (w2 + Os**2))
    if spectrum in ("ERRI-low", "ERRI-high"):
        Av, Aa, Ag = ERRI[spectrum[5:]]
        Oc, Or, Os, b = ERRI_OMEGA_C, ERRI_OMEGA_R, ERRI_OMEGA_S, ERRI_B
        base = Oc**2 / ((w2 + Or**2) * (w2 + Oc**2))
        if channel == "vertical":
            return Av * base
        if channel == "alignment":
            return Aa * base
        if channel == "cross_level":
            return (2 * b) ** 2 * (Av / b**2) * base * w2 / (w2 + Os**2)
        return Ag * base * w2 / (w2 + Os**2)
    raise ConfigError(f"spectrum {spectrum!r} is not one of {', '.join(SPECTRA)}.")


def synthesize(S, n: int, ds: float, wavelengths: tuple[float, float], rng: np.random.Generator) -> np.ndarray:
    """A zero-mean random profile x_j = sum_k a_k cos(Omega_k j ds + phi_k), j = 0..n-1 (spectral method).

    Omega_k = k dOmega on an FFT grid (dOmega = 2 pi / (M ds), M >= 2 n so the profile does not repeat),
    restricted to the band 2 pi / lambda_max <= Omega <= 2 pi / lambda_min; a_k = sqrt(2 S(Omega_k) dOmega)
    (one-sided S), phi_k uniform in [0, 2 pi). Evaluated with one inverse real FFT. Returns (n,) in m.
    """
    lo, hi = 2 * math.pi / wavelengths[1], 2 * math.pi / wavelengths[0]
    if not hi <= math.pi / ds:
        raise ConfigError(f"ds = {ds:g} m is too coarse for the shortest wavelength {wavelengths[0]:g} m.")
    M = 1 << max(10, int(math.ceil(math.log2(2 * n))))
    dw = 2 * math.pi / (M * ds)
    k = np.arange(M // 2 + 1)
    w = k * dw
    band = (w >= lo) & (w <= hi) & (k > 0) & (k < M // 2)
    phases = rng.uniform(0.0, 2 * math.pi, size=k.size)  # drawn for every bin: same seed, same signal
    X = np.zeros(k.size, dtype=complex)
    X[band] = np.sqrt(2.0 * S(w[band]) * dw) * np.exp(1j * phases[band]) * (M / 2)
    return np.fft.irfft(X, n=M)[:n]
