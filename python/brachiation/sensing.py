"""What a real robot's sensors and motors do in the closed loop (``track(sensors=,
actuators=)``), and the delay compensation its controller may apply.

The models run inside the Rust loop (``rust/control/sensing.rs``); this module holds their
parameters in SI units, checks them, and turns them into what the loop takes: the delay and
the control period in plant steps, and the taps of the speed filter.

- :class:`Sensors`: measurement delay (s), the control (and sampling) rate (Hz, zero-order
  hold between updates), encoder resolution on the actuated joints, joint speeds from the
  measured angles through a causal Savitzky–Golay derivative (SciPy's ``savgol_coeffs``),
  and an IMU on the passive joints (bias and white noise on the angle and on the rate).
- :class:`Actuators`: the motor torque follows the command through a first-order lag
  (time constant ``lag``, s) and the double-pendulum benchmark's torque-response factor
  ``response`` (per plant step ``a ← a + α(u − a)``, ``α = response·(1 − e^{−dt/lag})``),
  then torque noise (N·m) and saturation at the joint's limit.

Both default to ideal: ``Sensors()`` and ``Actuators()`` change nothing, and a run with them
is the same run to the bit. With ``compensate=True`` (the default of :func:`~brachiation.track`)
the controller rolls its own model forward over the known delay with the torques it
commanded, passed through the motor lag and response it knows (the values given here), before
it computes its law, and then inverts that lag (it commands what makes the motors it believes
apply its law's torque, within the limits): a robot knows its measurement latency and its
motors' step response, and nothing here uses the simulator's state.
"""

from __future__ import annotations

import math
from dataclasses import dataclass

import numpy as np
from scipy.signal import savgol_coeffs

from brachiation import validate
from brachiation.errors import ParameterError

__all__ = ["Actuators", "Sensors"]


@dataclass(frozen=True)
class Sensors:
    """The robot's sensors (SI units; every default is ideal).

    - ``delay``: measurement latency, s (rounded to plant steps, which it must be a whole
      number of to within 1 %).
    - ``rate``: control rate, Hz (``None``: every plant step). The controller runs every
      ``1/(rate·dt)`` plant steps — a whole number — and its torque is held in between.
    - ``encoder_counts``: counts per revolution of the actuated joints' encoders (``None``:
      exact angles); an angle reads as the nearest count.
    - ``speed_filter``: ``(window, polyorder)`` of the causal Savitzky–Golay derivative that
      estimates the speeds of the encoder joints from their last ``window`` measured angles,
      one control period apart (``None``: the true speeds, plus ``track``'s ``noise``). Its lag
      is :meth:`speed_lag`: ``(window − 1)/2`` periods for ``polyorder`` 1, none for a
      signal of degree ``polyorder`` when ``polyorder`` ≥ 2 (at the price of more noise).
    - ``imu``: the passive joints are read by an IMU (its angle and its gyro rate) instead of
      encoders, with ``imu_angle_bias`` rad, ``imu_angle_noise`` rad (σ),
      ``imu_rate_bias`` rad/s and ``imu_rate_noise`` rad/s (σ).
    """

    delay: float = 0.0
    rate: float | None = None
    encoder_counts: int | None = None
    speed_filter: tuple[int, int] | None = None
    imu: bool = False
    imu_angle_bias: float = 0.0
    imu_angle_noise: float = 0.0
    imu_rate_bias: float = 0.0
    imu_rate_noise: float = 0.0

    def __post_init__(self):
        validate.nonnegative(self.delay, "sensors.delay")
        if self.rate is not None:
            validate.positive(self.rate, "sensors.rate")
        if self.encoder_counts is not None:
            validate.count(self.encoder_counts, "sensors.encoder_counts", 1)
        if self.speed_filter is not None:
            try:
                window, order = self.speed_filter
            except (TypeError, ValueError):
                raise ParameterError(
                    f"`sensors.speed_filter` must be (window, polyorder), got {self.speed_filter!r}"
                ) from None
            validate.count(window, "sensors.speed_filter window", 2)
            validate.count(order, "sensors.speed_filter polyorder", 1)
            if order >= window:
                raise ParameterError(
                    f"`sensors.speed_filter`: polyorder {order} must be below the window {window}"
                )
        for name in ("imu_angle_bias", "imu_rate_bias"):
            validate.finite(getattr(self, name), f"sensors.{name}")
        for name in ("imu_angle_noise", "imu_rate_noise"):
            validate.nonnegative(getattr(self, name), f"sensors.{name}")

    def steps(self, value: float, dt: float, what: str) -> int:
        """``value`` s as a whole number of plant steps of ``dt`` s (1 % tolerance)."""
        k = value / dt
        if abs(k - round(k)) > 0.01 * max(1.0, k):
            raise ParameterError(
                f"`sensors.{what}` = {value:g} s is not a whole number of plant steps of "
                f"{dt:g} s; choose a multiple of the step"
            )
        return round(k)

    def control_every(self, dt: float) -> int:
        """Plant steps of ``dt`` s per control update."""
        if self.rate is None:
            return 1
        every = self.steps(1.0 / self.rate, dt, "rate (its period)")
        if every < 1:
            raise ParameterError(
                f"`sensors.rate` = {self.rate:g} Hz is faster than the plant step {dt:g} s"
            )
        return every

    def speed_taps(self, dt: float) -> np.ndarray:
        """The speed filter's taps, 1/s: ``q̇̂_k = Σ_j taps[j]·q̃_{k−j·m}`` (m: the control
        period in plant steps of ``dt`` s); empty without a filter."""
        if self.speed_filter is None:
            return np.zeros(0)
        window, order = self.speed_filter
        h = self.control_every(dt) * dt
        # Fitted over the last `window` samples, the derivative evaluated at the newest one.
        c = savgol_coeffs(window, order, deriv=1, delta=h, pos=window - 1, use="dot")
        return np.asarray(c[::-1], dtype=float)

    def speed_lag(self, dt: float) -> float:
        """The speed filter's lag at low frequencies, s: for a speed that grows linearly the
        estimate trails it by this (``−½ Σ_j taps[j]·(j·h)²``, h the control period)."""
        taps = self.speed_taps(dt)
        if taps.size == 0:
            return 0.0
        h = self.control_every(dt) * dt
        j = np.arange(taps.size) * h
        return float(-0.5 * np.dot(taps, j * j))

    def core_options(self, dt: float) -> dict:
        """The keyword arguments of ``_core.ClosedLoop`` for these sensors."""
        opts: dict = {}
        if self.encoder_counts is not None:
            opts["encoder_counts"] = int(self.encoder_counts)
        taps = self.speed_taps(dt)
        if taps.size:
            opts["velocity_taps"] = taps.tolist()
        if self.imu:
            opts["imu"] = (
                float(self.imu_angle_bias),
                float(self.imu_angle_noise),
                float(self.imu_rate_bias),
                float(self.imu_rate_noise),
            )
        every = self.control_every(dt)
        if every != 1:
            opts["control_every"] = every
        return opts


@dataclass(frozen=True)
class Actuators:
    """The robot's motors (SI units; every default is ideal).

    - ``lag``: time constant of the first-order lag from command to torque, s.
    - ``response``: the torque-response factor in (0, 2) of the double-pendulum benchmark:
      per plant step the torque closes this share of the gap to the command (times the lag's
      share ``1 − e^{−dt/lag}``); below 1 the motor lags, above 1 it overshoots.
    - ``noise``: white torque noise, N·m (σ), after the lag, before saturation.
    """

    lag: float = 0.0
    response: float = 1.0
    noise: float = 0.0

    def __post_init__(self):
        validate.nonnegative(self.lag, "actuators.lag")
        r = validate.positive(self.response, "actuators.response")
        if not r < 2.0:
            raise ParameterError(
                f"`actuators.response` must lie in (0, 2) (2 or more diverges), got {r:g}"
            )
        validate.nonnegative(self.noise, "actuators.noise")

    @property
    def ideal(self) -> bool:
        return self == Actuators()

    def time_constant(self, dt: float) -> float:
        """The first-order time constant, s, that the lag and response make at plant step
        ``dt`` s (``inf``-free: 0 for an ideal motor; ``nan`` when the response overshoots)."""
        alpha = self.response * (-math.expm1(-dt / self.lag) if self.lag > 0 else 1.0)
        if alpha >= 1.0:
            return 0.0 if alpha == 1.0 else math.nan
        return -dt / math.log1p(-alpha)

    def core_options(self) -> dict:
        """The keyword arguments of ``_core.ClosedLoop`` for these motors."""
        if self.ideal:
            return {}
        return {"actuators": (float(self.lag), float(self.response), float(self.noise))}


def loop_options(
    robot, sensors: Sensors | None, actuators: Actuators | None, dt: float, compensate: bool
) -> tuple[int, dict]:
    """The delay (plant steps) and the ``_core.ClosedLoop`` keyword arguments of a run's
    sensors and motors; with ``compensate``, the controller's model ``robot`` predicts over
    the delay under the lag and response it knows, and inverts that lag."""
    if sensors is not None and not isinstance(sensors, Sensors):
        raise ParameterError(f"`sensors` must be a brachiation.Sensors, got {sensors!r}")
    if actuators is not None and not isinstance(actuators, Actuators):
        raise ParameterError(f"`actuators` must be a brachiation.Actuators, got {actuators!r}")
    sensors = sensors or Sensors()
    actuators = actuators or Actuators()
    delay = sensors.steps(sensors.delay, dt, "delay")
    opts = {**sensors.core_options(dt), **actuators.core_options()}
    if compensate and (delay > 0 or not actuators.ideal):
        opts["compensation"] = (robot, delay, float(actuators.lag), float(actuators.response))
    return delay, opts
