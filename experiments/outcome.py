"""What one experiment run achieved: the record every example prints and the sweep tabulates.

``Outcome``: the figures of one run, in SI units (lengths reported in millimetres, as named).

On the virtual hand every figure is measured, the motion figures from the physics (ground
truth, not from the controller's own sensors). On a real hand only what the hand measures is
filled in (forces from the fingertip sensors, grasp size, mode changes, the release delay);
what only the simulator can know (lift, slip, drop, crush) is None, ``null`` in JSON, and the
verdict is on what the hand measured (:attr:`Outcome.ground_truth`).
"""

from __future__ import annotations

import json
import math
from dataclasses import asdict, dataclass, field
from typing import Any

#: The figures only the simulator can know: None in a real hand's outcome.
GROUND_TRUTH_FIELDS = ("lifted", "lift_mm", "slip_mm", "dropped", "crushed")
#: A real hand's ``details`` key: 1 when the active fingertips pressed on the object, in
#: GRASP, as the support step began (the hand's own evidence that it held the object).
GRIPPED = "gripped"
#: A real hand's ``details`` key: the commanded grasp size then, mm.
GRASP_SIZE_MM = "grasp_size_mm"
#: A real hand's ``details`` key: how many times the controller's mode changed.
MODE_CHANGES = "mode_changes"
#: Slip under this is a success, mm.
SLIP_LIMIT_MM = 5.0


@dataclass(frozen=True)
class Outcome:
    """One run. ``peak_normal_n`` is the largest normal force of any active fingertip (what
    crushes); ``mean_normal_n`` the mean over the active fingertips while holding.
    ``release_delay_s`` runs from the first touch of the support (or the person's push) to
    the controller's RELEASE; ``early_release`` means it let go before that (e.g. during
    transport). On a real hand the delay runs from the start of the operator's support (or
    push) step, and the fields of ``GROUND_TRUTH_FIELDS`` are None (not measured)."""

    experiment: str
    object: str
    grasp_type: str
    controller: str
    lifted: bool | None
    lift_mm: float | None
    slip_mm: float | None
    dropped: bool | None
    peak_normal_n: float
    mean_normal_n: float
    released: bool
    release_delay_s: float
    early_release: bool
    crushed: bool | None
    wall_s: float
    sim_s: float
    friction: float
    mass_kg: float
    log: str = ""
    plot: str = ""
    details: dict[str, float] = field(default_factory=dict)
    error: str = ""  # why the run stopped early (e.g. a servo's overload cut-off), if it did

    @property
    def ground_truth(self) -> bool:
        """The simulator's figures (lift, slip, drop, crush) were measured: a virtual run."""
        return all(getattr(self, name) is not None for name in GROUND_TRUTH_FIELDS)

    @property
    def held(self) -> bool:
        """Lifted, not dropped, not crushed, and let go only when it should (however much
        it slipped in the hand). Without ground truth (a real hand): the fingertips pressed
        on the object in GRASP until the support step, and it let go only then."""
        if not self.ground_truth:
            return (not self.error and self.details.get(GRIPPED) == 1.0
                    and not self.early_release and self.released)
        return (not self.error and bool(self.lifted) and not self.dropped and not self.crushed
                and not self.early_release and self.released)

    @property
    def success(self) -> bool:
        """Held, and slip under 5 mm (where slip is measured)."""
        slip = self.slip_mm
        return self.held and (slip is None or math.isnan(slip) or slip < SLIP_LIMIT_MM)

    def to_dict(self) -> dict[str, Any]:
        data = asdict(self)
        data["held"] = self.held
        data["success"] = self.success
        return data

    def to_json(self) -> str:
        """JSON with NaN written as null (and what was not measured: null too)."""
        def clean(v: Any) -> Any:
            if isinstance(v, dict):
                return {k: clean(x) for k, x in v.items()}
            return None if isinstance(v, float) and not math.isfinite(v) else v
        return json.dumps(clean(self.to_dict()), indent=2)

    def summary(self) -> str:
        """The one-line summary the example programs end with."""
        if not self.ground_truth:
            return self._hand_summary()
        verdict = "OK" if self.success else "FAILED"
        return (f"{self.experiment} [{verdict}]: {self.object} ({self.grasp_type}, "
                f"{self.controller}) lifted {self.lift_mm:.0f} mm, slip {self.slip_mm:.1f} mm, "
                f"peak {self.peak_normal_n:.2f} N, mean {self.mean_normal_n:.2f} N, "
                f"{'released' if self.released else 'not released'} "
                f"after {self.release_delay_s:.2f} s"
                f"{', DROPPED' if self.dropped else ''}{', CRUSHED' if self.crushed else ''}"
                f"{', EARLY RELEASE' if self.early_release else ''}; "
                f"{self.sim_s:.1f} s simulated in {self.wall_s:.1f} s")

    def _hand_summary(self) -> str:
        """A real hand's summary: the verdict on what the hand measured, said as such."""
        verdict = "OK" if self.success else "FAILED"
        gripped = self.details.get(GRIPPED) == 1.0
        if self.error:
            judged = f"stopped: {self.error}"
        elif self.early_release:
            judged = "let go before the support step (EARLY RELEASE)"
        elif not gripped:
            judged = "not held: the fingertips did not press on the object in GRASP when " \
                     "the support step began"
        elif self.released:
            judged = (f"held and released {self.release_delay_s:.2f} s after the support "
                      "step began")
        else:
            judged = "held, but not released after the support step"
        size = self.details.get(GRASP_SIZE_MM, math.nan)
        changes = self.details.get(MODE_CHANGES, math.nan)
        return (f"{self.experiment} [{verdict}]: {self.object} ({self.grasp_type}, "
                f"{self.controller}) on the hand, as its sensors measured: {judged}; "
                f"peak {_figure(self.peak_normal_n, '.2f', ' N')}, "
                f"mean {_figure(self.mean_normal_n, '.2f', ' N')}, "
                f"grasp size {_figure(size, '.1f', ' mm')}, "
                f"mode changes {_figure(changes, '.0f', '')}; lift, slip, drop and crush not "
                f"measured (only the simulator knows them); {self.wall_s:.1f} s")


def _figure(value: float, spec: str, unit: str) -> str:
    """``value`` formatted with its unit, or "n/a" when there is none (NaN)."""
    return f"{value:{spec}}{unit}" if math.isfinite(value) else "n/a"
