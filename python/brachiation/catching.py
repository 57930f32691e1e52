"""What a gripper did at a bar: :class:`Catch` (``Run.grasp``, ``Traversal.catches``); the
grasp itself is simulated in the core (``rust/grasp.rs``, ``brachiation.Bar``)."""

from __future__ import annotations

from dataclasses import dataclass

__all__ = ["Catch"]


@dataclass(frozen=True)
class Catch:
    """What the gripper did at a bar (:class:`~brachiation.Bar`): ``caught``; at the catch
    ``t`` (s), ``distance`` (tip–bar, m) and ``speed`` (tip speed, m/s) when it closed and
    ``energy_lost`` (J, kinetic energy removed by the inelastic catching impulse); on a miss
    those are NaN and ``reason`` says why (closest approach, its time and speed). ``max_drift``
    (m) is the largest tip–bar distance one plant step produced while hanging, before the
    constraint projection put the tip back."""

    caught: bool
    t: float = float("nan")
    speed: float = float("nan")
    energy_lost: float = float("nan")
    distance: float = float("nan")
    reason: str | None = None
    max_drift: float = 0.0

    @classmethod
    def _from_hook(cls, hook, t0: float = 0.0) -> Catch:
        if hook.capture is None:
            return cls(caught=False, reason=hook.reason)
        t, d, v, e = hook.capture
        return cls(True, t0 + t, v, e, d, None, hook.max_drift)

    def to_dict(self) -> dict:
        """JSON-ready fields (NaN as None)."""
        return {
            k: (None if isinstance(v, float) and v != v else v) for k, v in self.__dict__.items()
        }

    @classmethod
    def from_dict(cls, d: dict) -> Catch:
        """Inverse of :meth:`to_dict`."""
        nan = float("nan")
        return cls(**{k: (nan if v is None and k not in ("reason",) else v) for k, v in d.items()})
