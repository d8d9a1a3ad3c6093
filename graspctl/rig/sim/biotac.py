"""BioTac SP model: fingertip contact physics -> raw counts, vectorised over fingers and samples.

Numbers (SynTouch BioTac SP product manual and public recordings; DESIGN.md sections 3, 3b):

- **PDC** (static fluid pressure): 0-100 kPa at 36.5 Pa/count, idle ~2533-2543, rises with
  pressure, linear at low force and saturating near 2 N. Modelled as
  ``dPDC = PDC_SAT * (1 - exp(-F_n / PDC_F0))``: ~1000 counts/N at first, 76 % of saturation at
  2 N, never past the 12-bit ceiling (idle + 1400 < 4095).
- **PAC** (dynamic pressure): +-0.76 kPa at 0.37 Pa/count centred near 2048, band-pass
  10-1040 Hz, 2 kHz on the Shadow hand (two samples per 1 kHz cycle), delivered in batches with
  each ~100 Hz frame. Here: the fluid pressure above (in Pa, 36.5 Pa per PDC count) high-passed
  at 10 Hz, plus stick-slip vibration -- band-limited noise whose amplitude grows with normal
  force and (quadratically at low speed, saturating) with slip speed, so 0.15-1.5 mm/s creep
  stays near the noise floor and a real slide rings -- plus ~2 counts of noise.
- **Electrodes**: 24 impedance electrodes, idle ~2800-3700 differing per electrode, counts fall
  by tens to hundreds when the skin presses on them. Each electrode sits at a point of the core
  (:data:`ELECTRODE_POS_M`); its fall is weighted by its distance to the contact point on the
  distal phalanx (Gaussian, 5 mm) and by the normal force, saturating; tangential force shears
  the skin so electrodes on the leading side fall and on the trailing side rise, which is how a
  slide moves single electrodes by ~50-190 counts over seconds. Stable-contact
  sample-to-sample spread ~5 counts (Student-t noise: 1 % of changes beyond ~17).
- **TDC/TAC**: temperature (idle ~2450-2560) and its derivative; the heated core cools slowly in
  contact with a room-temperature object.
- Slow drift (random walk) on PDC, electrodes and TDC, and 12-bit quantisation. Every per-sensor
  constant and every noise sample comes from the seeded generator.
"""

from __future__ import annotations

import numpy as np
import numpy.typing as npt
from scipy import signal

from graspctl.frames import N_ELECTRODES

FloatArray = npt.NDArray[np.float64]

ADC_MAX = 4095
PDC_PA_PER_COUNT = 36.5
PAC_PA_PER_COUNT = 0.37
PAC_CENTRE = 2048.0
PDC_SAT = 1400.0
PDC_F0_N = 1.4
PDC_NOISE = 1.2
PAC_NOISE = 2.0
PAC_HP_HZ = 10.0
VIB_PA_PER_N = 30.0
"""Stick-slip vibration amplitude (rms Pa) per newton of normal force at full slip."""
VIB_V0_MPS = 0.005
"""Slip speed at which vibration reaches half its full amplitude (quadratic below)."""
VIB_BAND_HZ = (60.0, 600.0)
ELEC_SIGMA_M = 0.005
ELEC_F0_N = 1.0
ELEC_SHEAR_PER_N = 60.0
"""Electrode change (counts) per newton of tangential force, for an electrode 1 radius off-axis."""
ELEC_NOISE_SCALE = 2.6
ELEC_NOISE_DOF = 4.0


def _electrode_layout(radius: float = 0.0095, length: float = 0.026) -> FloatArray:
    """24 electrode points on the core, distal-phalanx frame (z along the finger, pad at -y).

    Loosely the BioTac SP layout: a dense palmar array, two lateral rows, a ring at the tip.
    """
    pts: list[tuple[float, float, float]] = []
    for z in (0.007, 0.012, 0.017, 0.021):  # palmar face, 3 columns x 4 rows
        for x in (-0.0045, 0.0, 0.0045):
            pts.append((x, -radius, z))
    for z in (0.008, 0.014, 0.020):  # lateral rows
        for side in (-1.0, 1.0):
            pts.append((side * radius, -0.3 * radius, z))
    tip = length - 0.002
    for ang in np.linspace(0, 2 * np.pi, 6, endpoint=False):  # tip ring, mostly palmar
        pts.append((0.6 * radius * np.cos(ang), -0.6 * radius + 0.4 * radius * np.sin(ang), tip))
    assert len(pts) == N_ELECTRODES
    return np.asarray(pts)


ELECTRODE_POS_M = _electrode_layout()


class _NoiseTable:
    """A long seeded table of noise read in consecutive slices (cheaper than fresh draws).

    Drawing a few dozen numbers costs more in call overhead than in arithmetic, and this runs
    100 times per simulated second; the table is long enough (tens of seconds) that a trial
    never sees a repeat pattern that matters, and jumps to a random place when it wraps.
    """

    def __init__(self, table: FloatArray, rng: np.random.Generator) -> None:
        self.t = table
        self.n = table.shape[0]
        self.i = 0
        self.rng = rng

    def take(self, m: int) -> FloatArray:
        if self.i + m > self.n:
            self.i = int(self.rng.integers(0, max(1, self.n - m)))
        out = self.t[self.i : self.i + m]
        self.i += m
        return out


class BioTacBank:
    """All BioTacs of one hand: per-sensor constants, filter, drift and noise state, seeded."""

    def __init__(self, n: int, rng: np.random.Generator, pac_rate_hz: float, noise: bool) -> None:
        self.n = n
        self.rng = rng
        self.noise = noise
        self.pac_rate_hz = pac_rate_hz
        self.pdc_idle = rng.uniform(2533.0, 2543.0, n)
        self.tdc_idle = rng.uniform(2450.0, 2560.0, n)
        self.tac_idle = rng.uniform(2040.0, 2056.0, n)
        self.pac_idle = rng.uniform(2048.0, 2056.0, n)
        self.elec_idle = rng.uniform(2800.0, 3700.0, (n, N_ELECTRODES))
        self.elec_depth = rng.uniform(150.0, 420.0, (n, N_ELECTRODES))
        self.pdc_gain = rng.uniform(0.9, 1.1, n)
        self._p_scale = PDC_PA_PER_COUNT * self.pdc_gain * PDC_SAT  # Pa at saturation
        # Drift state (random walks) and the thermal state.
        self.pdc_drift = np.zeros(n)
        self.elec_drift = np.zeros((n, N_ELECTRODES))
        self.tdc_drift = np.zeros(n)
        self.cooling = np.zeros(n)  # counts of TDC fall from contact heat flow
        self._last_tdc = self.tdc_idle.copy()
        # PAC: first-order high-pass (10 Hz) of the fluid pressure, state carried across batches.
        nyq = pac_rate_hz / 2
        self._hp_b, self._hp_a = signal.butter(1, PAC_HP_HZ / nyq, btype="highpass")
        self._hp_zi: FloatArray | None = None
        # Stick-slip texture: band-limited noise (VIB_BAND_HZ), unit rms, precomputed.
        lo, hi = VIB_BAND_HZ
        sos = signal.butter(2, [lo / nyq, min(hi, 0.9 * nyq) / nyq], btype="band", output="sos")
        m = int(40 * pac_rate_hz)
        vib = signal.sosfilt(sos, rng.normal(size=(m, n)), axis=0)
        vib /= np.sqrt(np.mean(vib**2))
        self._vib = _NoiseTable(vib, rng)
        self._pac_noise = _NoiseTable(rng.normal(0.0, PAC_NOISE if noise else 0.0, (m, n)), rng)
        k = 4096
        self._elec_noise = _NoiseTable(
            ELEC_NOISE_SCALE * rng.standard_t(ELEC_NOISE_DOF, (k, n, N_ELECTRODES))
            if noise
            else np.zeros((k, n, N_ELECTRODES)),
            rng,
        )
        self._slow_noise = _NoiseTable(
            rng.normal(0.0, 1.0, (k, 3, n)) * np.array([PDC_NOISE, 1.0, 1.5])[None, :, None]
            if noise
            else np.zeros((k, 3, n)),
            rng,
        )
        self._walk = _NoiseTable(rng.normal(0.0, 1.0, (k, n, N_ELECTRODES + 2)), rng)
        self._elec_lateral = ELECTRODE_POS_M[:, :2].T / 0.0095  # (2, 24) offset directions
        self._inv2s2 = 1.0 / (2 * ELEC_SIGMA_M**2)

    # ---------------------------------------------------------------------------------- PAC ---

    def pressure_pa(self, normal_n: FloatArray) -> FloatArray:
        """Fluid pressure above idle (Pa) for normal force (..., n) >= 0."""
        return self._p_scale * (1.0 - np.exp(normal_n * (-1.0 / PDC_F0_N)))

    def pac(self, normal_n: FloatArray, slip_mps: FloatArray) -> npt.NDArray[np.int32]:
        """PAC counts for consecutive samples (m, n) at the PAC rate."""
        m = normal_n.shape[0]
        p = self.pressure_pa(normal_n)
        if self._hp_zi is None:  # start the high-pass at rest on the first value
            self._hp_zi = signal.lfilter_zi(self._hp_b, self._hp_a)[:, None] * p[:1]
        hp, self._hp_zi = signal.lfilter(self._hp_b, self._hp_a, p, axis=0, zi=self._hp_zi)
        v2 = slip_mps * slip_mps * (1.0 / VIB_V0_MPS**2)
        amp = (VIB_PA_PER_N / PAC_PA_PER_COUNT) * normal_n * (v2 / (1.0 + v2))
        counts = self.pac_idle + hp * (1.0 / PAC_PA_PER_COUNT) + amp * self._vib.take(m)
        counts += self._pac_noise.take(m)
        return np.minimum(np.maximum(np.rint(counts), 0), ADC_MAX).astype(np.int32)

    # ------------------------------------------------------------------ PDC, electrodes, T ---

    def slow(
        self,
        normal_n: FloatArray,
        tangential_vec_local: FloatArray,
        contact_local_m: FloatArray,
        dt_s: float,
    ) -> tuple[
        npt.NDArray[np.int32], npt.NDArray[np.int32], npt.NDArray[np.int32], npt.NDArray[np.int32]
    ]:
        """PDC, TDC, TAC (k, n) and electrodes (k, n, 24) for k samples ``dt_s`` apart.

        ``tangential_vec_local`` (k, n, 3) and ``contact_local_m`` (k, n, 3) are in each
        finger's distal frame (``contact_local_m`` far away where there is no contact).
        """
        k = normal_n.shape[0]
        if self.noise:
            # Slow drift: random walks of a few counts per minute (one step per batch).
            w = self._walk.take(1)[0] * np.sqrt(k * dt_s)
            self.pdc_drift += 0.25 * w[:, 0]
            self.tdc_drift += 0.3 * w[:, 1]
            self.elec_drift += 0.35 * w[:, 2:]
        pdc = (self.pdc_idle + self.pdc_drift) + self.pressure_pa(normal_n) * (
            1.0 / PDC_PA_PER_COUNT
        )
        # Electrodes: pressure near the contact point, plus skin shear.
        diff = ELECTRODE_POS_M[None, None] - contact_local_m[:, :, None, :]
        w = np.exp((diff * diff).sum(-1) * -self._inv2s2)  # (k, n, 24)
        press = self.elec_depth * (1.0 - np.exp(w * (normal_n * (-1.0 / ELEC_F0_N))[:, :, None]))
        shear = (ELEC_SHEAR_PER_N * tangential_vec_local[:, :, :2]) @ self._elec_lateral
        elec = (self.elec_idle + self.elec_drift) - press - shear + self._elec_noise.take(k)
        # Temperature: the core cools towards ~60 counts below idle in contact (tau ~8 s),
        # one update per batch (the thermal time constants are seconds).
        fn = normal_n[-1]
        target = np.where(fn > 0.05, 60.0 * (1 - np.exp(-fn)), 0.0)
        self.cooling += (target - self.cooling) * min(1.0, k * dt_s / 8.0)
        tdc = self.tdc_idle + self.tdc_drift - self.cooling
        tac = self.tac_idle - 40.0 * (tdc - self._last_tdc)
        self._last_tdc = tdc
        sn = self._slow_noise.take(k)  # (k, 3, n)
        pdc = pdc + sn[:, 0]
        tdc_k = tdc + sn[:, 1]
        tac_k = tac + sn[:, 2]

        def q(x: FloatArray) -> npt.NDArray[np.int32]:
            return np.minimum(np.maximum(np.rint(x), 0), ADC_MAX).astype(np.int32)

        return q(pdc), q(tdc_k), q(tac_k), q(elec)
