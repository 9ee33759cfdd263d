"""The trimmed wingbeat flown again to record what the model draws (Fig. 2 and the force
history of the study)."""

from __future__ import annotations

import json
import weakref
from collections import OrderedDict
from dataclasses import replace
from typing import Any

from insectdyn.aero import resolve_aero
from insectdyn.flight.simulate import Trajectory, simulate
from insectdyn.flight.trim import TrimResult
from insectdyn.model.urdf import InsectModel
from insectdyn.study.tasks import StudyTask

_FLOWN: OrderedDict[tuple, tuple[weakref.ref, tuple[Any, Any]]] = OrderedDict()
"""The latest flights of :func:`snapshot_frame` (a model's report and the paired Fig. 2 draw
the same wingbeat: the ``uvlm+body`` one is a second of simulation); 0.1-0.3 MB each (the frame's
wake and body panels)."""
_FLOWN_KEPT = 8


def snapshot_frame(model: InsectModel, trim_dict: dict[str, Any], task: StudyTask,
                   ) -> tuple[Any, Any]:
    """Fly the trimmed wingbeat with ``task``'s model recording its frames: (trajectory of the
    last wingbeat, the frame at mid-downstroke of the second wingbeat or ``None``). A stateful
    model flies two wingbeats (the wake develops over the first). The same model, task and trim
    asked again get the same flight, not flown again."""
    key = (id(model), task, json.dumps(trim_dict, sort_keys=True, default=str))
    if key not in _FLOWN or _FLOWN[key][0]() is not model:  # a gone model's id is reused
        _FLOWN[key] = (weakref.ref(model), _fly(model, trim_dict, task))
        while len(_FLOWN) > _FLOWN_KEPT:
            _FLOWN.popitem(last=False)
    return _FLOWN[key][1]


def _fly(model: InsectModel, trim_dict: dict[str, Any], task: StudyTask) -> tuple[Any, Any]:
    tr = TrimResult.from_dict(trim_dict)
    kin, n = tr.kinematics, tr.n_steps
    am = resolve_aero(task.aero_model(model), model)
    beats = 2 if am.stateful else 1
    am.record_frames = True
    try:
        traj = simulate(model, kin, am, t_end=beats * kin.period, x0=tr.x0, steps_per_cycle=n)
    finally:
        am.record_frames = False
    frame = traj.aero_frames[n + n // 4] if traj.aero_frames and beats == 2 else None
    return _last(traj, n), frame


def _last(traj: Trajectory, n: int) -> Trajectory:
    """The last wingbeat's states and loads (its frames left out: the one drawn is returned
    beside it, all of them are megabytes)."""
    return replace(traj, t=traj.t[-n - 1:], q=traj.q[-n - 1:], v=traj.v[-n - 1:],
                   wrenches=traj.wrenches[-n - 1:], aero_frames=None)
