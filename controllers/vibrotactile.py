"""Vibrotactile load feedback of the Int²Bot knee orthosis (seed 003 §II-C, §III-C).

"An intuitive haptic feedback might be reached by vibrations scaled proportionally to the mechanical
knee load in amplitude or frequency", kept in 3–40 Hz, the band of the Merkel receptors and Meissner
corpuscles below the epidermis (Pacinian corpuscles, 250–350 Hz, are not addressed). Two motors sit
over musculus rectus femoris and adductor magnus.

The law maps the load fraction x = min(gain |load| / load_max, 1) onto one command per motor:
- ``mode="amplitude"``: amplitude x (0–1, fraction of the driver's full scale) at a fixed frequency;
- ``mode="frequency"``: frequency f_min + (f_max - f_min) x (3 Hz at no load, 40 Hz at load_max) at
  a fixed amplitude, i.e. the load range is mapped proportionally onto the band.
The command is abstract (amplitude, frequency); an eccentric-mass motor couples the two, a linear
resonant or voice-coil actuator on a DC driver board can set them separately. Pure: no I/O.
"""

from __future__ import annotations

from dataclasses import dataclass

BAND_HZ = (3.0, 40.0)  # Merkel/Meissner band, seed §III-C
MODES = ("amplitude", "frequency")


@dataclass(frozen=True)
class VibrotactileFeedback:
    load_max: float  # load giving full amplitude / the top of the band [N m]
    mode: str = "amplitude"
    frequency_hz: float = 20.0  # fixed frequency in amplitude mode
    amplitude: float = 0.5  # fixed amplitude in frequency mode (0–1)
    band_hz: tuple[float, float] = BAND_HZ

    def __post_init__(self):
        if self.mode not in MODES:
            raise ValueError(f"mode must be one of {MODES}, got {self.mode!r}")
        if not self.load_max > 0:
            raise ValueError("load_max must be > 0")
        f_lo, f_hi = self.band_hz
        if not 0 < f_lo < f_hi:
            raise ValueError("band_hz must be 0 < low < high")
        if not f_lo <= self.frequency_hz <= f_hi:
            raise ValueError(f"frequency_hz must lie in the band {self.band_hz} Hz")
        if not 0.0 <= self.amplitude <= 1.0:
            raise ValueError("amplitude must lie in [0, 1]")

    def load_fraction(self, load: float, gain: float = 1.0) -> float:
        x = gain * abs(load) / self.load_max
        return 1.0 if not x < 1.0 else x if x > 0.0 else 0.0  # NaN load -> 1 (fails loud, stays in band)

    def command(self, load: float, gain: float = 1.0) -> tuple[float, float]:
        """(amplitude 0–1, frequency [Hz]) for one motor at knee load ``load`` [N m]."""
        x = self.load_fraction(load, gain)
        if self.mode == "amplitude":
            return x, self.frequency_hz
        f_lo, f_hi = self.band_hz
        return self.amplitude, f_lo + (f_hi - f_lo) * x


def static_knee_load_max(m_t: float, l_tp: float, g: float = 9.81) -> float:
    """The largest static knee load of a thigh of mass m_t with its COM l_tp from the knee: m_t g l_t'."""
    return m_t * g * l_tp
