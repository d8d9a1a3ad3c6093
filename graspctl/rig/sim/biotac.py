"""BioTac SP model: fingertip contact physics -> raw counts, vectorised over fingers and samples.

Numbers (SynTouch BioTac SP product manual and public recordings; docs/sensors.md):

- **PDC** (static fluid pressure): 0-100 kPa at 36.5 Pa/count, idle ~2533-2543, rises with
  pressure, linear at low force and saturating near 2 N. Modelled as
  ``dPDC = PDC_SAT * (1 - exp(-F_n / PDC_F0))``: ~1000 counts/N at first, 76 % of saturation at
  2 N, never past the 12-bit ceiling (idle + 1400 < 4095).
- **Skin**: the fluid-filled skin compresses over tens of ms, so the fluid pressure (PDC, PAC)
  and the electrodes follow the contact force through a first-order lag, ``SKIN_TAU_S``
  (:meth:`BioTacBank.skin_force_into`): a step of force reaches 39 % in one 10 ms frame and
  90 % in ~46 ms, where a rigid tip jumped to its level (and a 500-count impact spike) within
  one frame (docs/sensors.md). The contact force itself (truth) is not lagged.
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

import math

import numpy as np
import numpy.typing as npt

from graspctl.frames import N_ELECTRODES
from graspctl.rig.sim import pac_filters
from graspctl.rig.sim.products import ordered_matmul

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
SKIN_TAU_S = 0.02
"""Time constant of the skin's compression: force -> felt force (fluid pressure, electrodes).
10-90 % rise = 2.2 tau = 44 ms, inside the 20-60 ms a real BioTac's skin takes at a tip
contact (docs/sensors.md)."""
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
    """All BioTacs of one hand: per-sensor constants, filter, drift and noise state, seeded.

    The hot path (:meth:`pac_into`, :meth:`slow_into`) writes float counts into views of a
    caller's buffer so that the caller quantises every channel of a batch in one go
    (:func:`quantise`); each costs a fixed few dozen numpy calls whatever the batch size, over
    all fingers at once. Constants that only scale a noise table are folded into it at
    construction (the same draws, in the same order, as one draw per use would give).
    """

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
        # Slow state per finger: PDC, TDC, 24 electrodes, each idle + drift (random walks), the
        # PDC with its saturation offset and the electrodes less their full depth folded in
        # (see slow_into).
        self._pdc_sat = self._p_scale / PDC_PA_PER_COUNT
        self._state = np.concatenate(
            (
                (self.pdc_idle + self._pdc_sat)[:, None],
                self.tdc_idle[:, None],
                self.elec_idle - self.elec_depth,
            ),
            1,
        )
        self._drift_gain = np.array([0.25, 0.3] + [0.35] * N_ELECTRODES)
        # PAC: first-order high-pass (10 Hz) of the fluid pressure, state carried across batches
        # (applied as one matrix product per block, see _hp_matrix).
        b, a, zi0, sos = pac_filters.designs(pac_rate_hz, PAC_HP_HZ, VIB_BAND_HZ)
        self._hp_b, self._hp_a = b, a
        self._hp_zi0 = zi0
        self._hp_z: FloatArray | None = None
        self._hp_cache: dict[int, FloatArray] = {}
        self._paug = np.empty((_HP_BLOCK + 1, n))
        # Stick-slip texture: band-limited noise (VIB_BAND_HZ), unit rms, precomputed; stored
        # already times the full-slip amplitude per newton, in counts.
        m = int(40 * pac_rate_hz)
        vib = pac_filters.bandpass_columns(sos, rng.normal(size=(m, n)))
        vib /= np.sqrt(np.mean(vib**2))
        self._vib = _NoiseTable(vib * (VIB_PA_PER_N / PAC_PA_PER_COUNT), rng)
        # PAC noise, stored with each sensor's idle level added.
        pac_noise = rng.normal(0.0, PAC_NOISE if noise else 0.0, (m, n))
        self._pac_noise = _NoiseTable(self.pac_idle + pac_noise, rng)
        k = 4096
        self._elec_noise = _NoiseTable(
            ELEC_NOISE_SCALE * rng.standard_t(ELEC_NOISE_DOF, (k, n, N_ELECTRODES))
            if noise
            else np.zeros((k, n, N_ELECTRODES)),
            rng,
        )
        slow = (
            rng.normal(0.0, 1.0, (k, 3, n)) * np.array([PDC_NOISE, 1.0, 1.5])[None, :, None]
            if noise
            else np.zeros((k, 3, n))
        )  # (k, channel, finger) as drawn; stored (k, finger, channel) to match the output
        self._slow_noise = _NoiseTable(np.ascontiguousarray(slow.transpose(0, 2, 1)), rng)
        self._walk = _NoiseTable(rng.normal(0.0, 1.0, (k, n, N_ELECTRODES + 2)), rng)
        self._elec_shear = ELEC_SHEAR_PER_N * ELECTRODE_POS_M[:, :2].T / 0.0095  # (2, 24)
        # Electrode weight exp(log(F/F0) - |c - e|^2 / (2 s^2)) as one product of the augmented
        # contact [c, |c|^2, 1, log(F/F0)] with this (6, 24) matrix.
        inv2s2 = 1.0 / (2 * ELEC_SIGMA_M**2)
        e = ELECTRODE_POS_M
        self._elec_aug = np.vstack(
            (
                2 * inv2s2 * e.T,
                np.full(N_ELECTRODES, -inv2s2),
                -inv2s2 * (e * e).sum(1),
                np.ones(N_ELECTRODES),
            )
        )
        self._cool = [0.0] * n
        self._skin_z = [0.0] * n  # skin lag state: (1 - a) * felt force after the last step
        self._last_tdc_l = self.tdc_idle.tolist()
        self._tac_idle_l = self.tac_idle.tolist()

    # --------------------------------------------------------------------------------- skin ---

    def skin_force_into(self, normal_n: FloatArray, dt_s: float, out: FloatArray) -> None:
        """The force the fluid feels, for consecutive physics steps ``normal_n`` (k, n) ``dt_s``
        apart, into ``out`` (k, n): the contact force through the skin's first-order lag
        (``SKIN_TAU_S``), state carried across calls.

        ``y[i] = a x[i] + (1 - a) y[i-1]`` written as ``scipy.signal.lfilter([a], [1, a - 1])``
        evaluates it (transposed direct form II: ``y = z + a x``, ``z = -(a - 1) y``), in the same
        operations and order, so the numbers are that filter's to the bit; in Python floats,
        because a batch is a handful of steps and five fingers, where lfilter's call overhead
        was most of the cost.
        """
        a = 1.0 - math.exp(-dt_s / SKIN_TAU_S)
        r = -(a - 1.0)  # lfilter's -a1; equal to 1 - a (rounding is symmetric)
        z = self._skin_z
        rows = []
        for x in normal_n.tolist():
            y = [zi + a * xi for zi, xi in zip(z, x, strict=True)]
            z = [r * yi for yi in y]
            rows.append(y)
        out[...] = rows
        self._skin_z = z

    # ---------------------------------------------------------------------------------- PAC ---

    def pressure_pa(self, normal_n: FloatArray) -> FloatArray:
        """Fluid pressure above idle (Pa) for normal force (..., n) >= 0."""
        return self._p_scale * (1.0 - np.exp(normal_n * (-1.0 / PDC_F0_N)))

    def _hp_matrix(self, m: int) -> FloatArray:
        """The 10 Hz high-pass over m samples as one (m+1, m+1) matrix on [x; z].

        ``lfilter`` (transposed direct form II, first order): ``y[i] = b0 x[i] + z[i-1]``,
        ``z[i] = b1 x[i] - a1 y[i]``; unrolled, ``y = H x + r^i z`` and the carried state
        ``z' = c r^(m-1-j) x[j] + r^m z`` with ``r = -a1``, ``c = b1 + r b0``. Rows of ``y``
        come out already in PAC counts (/ PAC_PA_PER_COUNT).
        """
        got = self._hp_cache.get(m)
        if got is not None:
            return got
        b0, b1 = float(self._hp_b[0]), float(self._hp_b[1])
        r = -float(self._hp_a[1]) / float(self._hp_a[0])
        c = b1 + r * b0
        i = np.arange(m + 1)
        lag = i[:, None] - 1 - i[None, :]  # n-1-j
        a = np.where(lag >= 0, c * r ** np.maximum(lag, 0), 0.0)
        a[i[:m], i[:m]] = b0
        a[:, m] = r**i
        a[m, :m] = c * r ** (m - 1 - i[:m])
        a[:m] *= 1.0 / PAC_PA_PER_COUNT
        self._hp_cache[m] = a
        return a

    def pac_into(self, normal_n: FloatArray, slip_mps: FloatArray, out: FloatArray) -> None:
        """PAC float counts for consecutive samples (m, n) at the PAC rate, into ``out`` (m, n).

        The fluid pressure high-passed at 10 Hz, plus stick-slip vibration (band-limited noise
        times normal force times a saturating function of slip speed), plus noise.
        """
        m = normal_n.shape[0]
        vib = self._vib.take(m)
        noise_idle = self._pac_noise.take(m)
        for s in range(0, m, _HP_BLOCK):
            e = min(m, s + _HP_BLOCK)
            mm = e - s
            p = self._paug[: mm + 1]
            x = p[:mm]
            np.multiply(normal_n[s:e], -1.0 / PDC_F0_N, out=x)
            np.exp(x, out=x)
            np.subtract(1.0, x, out=x)
            x *= self._p_scale
            if self._hp_z is None:  # start the high-pass at rest on the first value
                self._hp_z = self._hp_zi0 * x[0]
            p[mm] = self._hp_z
            hz = ordered_matmul(self._hp_matrix(mm), p)
            self._hp_z = hz[mm]
            # amplitude: normal * v^2 / (v0^2 + v^2), times the (scaled) texture
            sl = slip_mps[s:e]
            q = sl * sl
            amp = normal_n[s:e] * q
            q += VIB_V0_MPS**2
            amp /= q
            amp *= vib[s:e]
            o = out[s:e]
            np.add(amp, hz[:mm], out=o)
            o += noise_idle[s:e]

    # ------------------------------------------------------------------ PDC, electrodes, T ---

    def slow_into(
        self,
        normal_n: FloatArray,
        tangential_local: FloatArray,
        contact_aug: FloatArray,
        dt_s: float,
        out_scalar: FloatArray,
        out_elec: FloatArray,
    ) -> None:
        """PDC, TDC, TAC and the 24 electrodes for k samples ``dt_s`` apart, as float counts.

        ``normal_n`` (k, n); ``tangential_local`` (k, n, 2): the tangential force's first two
        components in each finger's distal frame (z, along the finger, does not shear the
        electrodes); ``contact_aug`` (k, n, 6): the contact point ``c`` in that frame,
        ``|c|^2``, 1 and ``log(F_n / ELEC_F0_N)`` (very negative where there is no contact).
        Writes ``out_scalar`` (k, n, 3: PDC, TDC, TAC) and ``out_elec`` (k, n, 24), unquantised.
        """
        k = normal_n.shape[0]
        st = self._state
        if self.noise:
            # Slow drift: random walks of a few counts per minute (one step per batch).
            w = self._walk.take(1)[0] * math.sqrt(k * dt_s)
            w *= self._drift_gain
            st += w
        # Electrodes: idle - depth * (1 - exp(-(F/F0) * exp(-|c - e|^2 / (2 s^2)))) - shear,
        # i.e. (idle - depth) + depth * exp(-exp(aug @ M)) - shear, plus noise. The products in
        # one summation order on every machine (products.py), as the compiled loops sum them.
        g = ordered_matmul(contact_aug, self._elec_aug)
        np.exp(g, out=g)
        np.negative(g, out=g)
        np.exp(g, out=g)
        g *= self.elec_depth
        g += st[:, 2:]
        g -= ordered_matmul(tangential_local, self._elec_shear)
        np.add(g, self._elec_noise.take(k), out=out_elec)
        # Temperature: the core cools towards ~60 counts below idle in contact (tau ~8 s),
        # one update per batch (the thermal time constants are seconds). Five numbers: floats.
        a = min(1.0, k * dt_s / 8.0)
        cool, last, tac_idle = self._cool, self._last_tdc_l, self._tac_idle_l
        tdc_b = st[:, 1].tolist()
        base3 = []
        for i, fn in enumerate(normal_n[-1].tolist()):
            target = 60.0 * (1 - math.exp(-fn)) if fn > 0.05 else 0.0
            cool[i] += (target - cool[i]) * a
            tdc = tdc_b[i] - cool[i]
            base3.append((0.0, tdc, tac_idle[i] - 40.0 * (tdc - last[i])))
            last[i] = tdc
        np.add(self._slow_noise.take(k), base3, out=out_scalar)
        # PDC: idle + drift + saturation * (1 - exp(-F/F0)) (saturation folded into the state).
        e = normal_n * (-1.0 / PDC_F0_N)
        np.exp(e, out=e)
        e *= -self._pdc_sat
        e += st[:, 0]
        out_scalar[..., 0] += e


_HP_BLOCK = 64
"""PAC samples per high-pass matrix product (longer batches are filtered block by block)."""


def quantise(x: FloatArray) -> npt.NDArray[np.int32]:
    """Round to 12-bit counts (0..4095), in place on a float array; returns int32."""
    np.rint(x, out=x)
    np.maximum(x, 0.0, out=x)
    np.minimum(x, ADC_MAX, out=x)
    return x.astype(np.int32)
