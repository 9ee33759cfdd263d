"""Checkpoint store of a study: one JSON file per finished task, written at once.

Layout of a results folder::

    manifest.json          what the folder holds: insectdyn version, insect model (name and
                           SHA-256 of its parameters and URDF), aerodynamic model, resolution
    tasks/<key>.json       one finished task: its key, spec, the manifest it was computed
                           under and its result

Every file is written atomically (temporary file, fsync, ``os.replace``, fsync of the folder),
so a run killed at any moment (SIGKILL) leaves each task file either complete or absent.
A folder whose manifest differs from the run's (another version, model or resolution) is
refused with :class:`ParameterError` rather than mixed in: its numbers belong to another study,
and deleting them is the user's call. A task file that cannot be trusted — damaged (not JSON,
truncated, no result) or computed under another manifest (stale or foreign) — is named in one
line and recomputed: a task is a pure function of its inputs, so recomputing it loses nothing.
"""

from __future__ import annotations

import dataclasses
import hashlib
import json
import os
from collections.abc import Callable
from pathlib import Path
from typing import Any

import numpy as np

import insectdyn
from insectdyn.errors import ParameterError
from insectdyn.model.urdf import InsectModel
from insectdyn.study.tasks import StudyTask

MANIFEST = "manifest.json"


def _jsonable(x: Any) -> Any:
    if isinstance(x, np.ndarray):
        return x.tolist()
    if isinstance(x, np.generic):
        return x.item()
    return str(x)


def model_fingerprint(model: InsectModel) -> dict[str, str]:
    """Name and SHA-256 of an insect model's parameter values and URDF text (what its numbers
    depend on; not where the files lie nor their provenance notes)."""
    values = {k: v for k, v in dataclasses.asdict(model.params).items()
              if k not in ("path", "provenance")}
    h = hashlib.sha256(json.dumps(values, sort_keys=True, default=_jsonable).encode())
    urdf = Path(model.urdf_path)
    if urdf.is_file():
        h.update(urdf.read_bytes())
    return {"name": model.params.name, "sha256": h.hexdigest()}


def study_manifest(model: InsectModel, aero: str, n_steps: int | None,
                   options: dict[str, Any] | None = None,
                   resolution: str = "default") -> dict[str, Any]:
    """What a results folder holds; two runs may share a folder only with equal manifests.
    The resolution is its name (``"default"``, ``"quick"``), the time steps per wingbeat and
    the model's options (e.g. the UVLM lattice)."""
    return {"insectdyn": insectdyn.__version__, "model": model_fingerprint(model),
            "aero": aero, "resolution": {"name": resolution, "n_steps": n_steps,
                                         "options": dict(options or {})}}


def _difference(old: dict[str, Any], new: dict[str, Any]) -> str:
    """Why two manifests differ, in words: stale (version, resolution) or foreign (model)."""
    why = []
    if old.get("insectdyn") != new["insectdyn"]:
        why.append(f"stale: insectdyn {old.get('insectdyn')}, this is {new['insectdyn']}")
    if old.get("resolution") != new["resolution"]:
        why.append(f"stale: resolution {old.get('resolution')}, this run {new['resolution']}")
    if old.get("model") != new["model"]:
        om = old.get("model") or {}
        why.append(f"foreign: model {om.get('name')!r} ({str(om.get('sha256'))[:12]}), "
                   f"this run {new['model']['name']!r} ({new['model']['sha256'][:12]})")
    if old.get("aero") != new["aero"]:
        why.append(f"foreign: aero {old.get('aero')!r}, this run {new['aero']!r}")
    return "; ".join(why) or "different manifest"


def write_atomic(path: Path, text: str) -> None:
    """Write ``text`` to ``path`` so that a crash leaves either the old or the new file."""
    tmp = path.with_name(f".{path.name}.{os.getpid()}.tmp")
    with open(tmp, "w") as fh:
        fh.write(text)
        fh.flush()
        os.fsync(fh.fileno())
    os.replace(tmp, path)
    fd = os.open(path.parent, os.O_RDONLY)
    try:
        os.fsync(fd)  # the rename itself survives a power cut
    finally:
        os.close(fd)


class TaskStore:
    """The task files of one results folder under one manifest.

    ``warn`` receives one line per task file that is not trusted (and is recomputed)."""

    def __init__(self, folder: str | Path, manifest: dict[str, Any],
                 warn: Callable[[str], None] = print) -> None:
        self.folder = Path(folder)
        self.manifest = manifest
        self.warn = warn
        self.tasks = self.folder / "tasks"
        try:
            self.tasks.mkdir(parents=True, exist_ok=True)
            self._check_manifest()
            for tmp in self.tasks.glob(".*.tmp"):  # left by a killed run
                tmp.unlink()
        except OSError as exc:
            raise ParameterError(f"--out {self.folder}: cannot be written "
                                 f"({exc.strerror or exc})") from None

    def _check_manifest(self) -> None:
        path = self.folder / MANIFEST
        if path.is_file():
            try:
                old = json.loads(path.read_text())
            except (json.JSONDecodeError, UnicodeDecodeError) as exc:
                self.warn(f"{path}: damaged ({exc}); rewritten, each task file is checked "
                          "on its own")
            else:
                if old != self.manifest:
                    why = _difference(old, self.manifest)
                    raise ParameterError(f"--out {self.folder} holds another study ({why}); not "
                                         "mixed in: choose another --out or remove that folder")
        write_atomic(path, json.dumps(self.manifest, indent=1))

    def path(self, task: StudyTask) -> Path:
        return self.tasks / f"{task.key}.json"

    def load(self, task: StudyTask) -> dict[str, Any] | None:
        """The finished result of ``task``, or ``None`` if it must be computed (absent, or
        untrusted: then named through ``warn``)."""
        path = self.path(task)
        if not path.is_file():
            return None
        why = None
        try:
            data = json.loads(path.read_text())
        except (json.JSONDecodeError, UnicodeDecodeError) as exc:
            why = f"damaged ({type(exc).__name__}: {exc})"
        else:
            if isinstance(data, dict) and "manifest" not in data and "trim" in data:
                why = "stale: written by an insectdyn without study manifests"
            elif not (isinstance(data, dict) and isinstance(data.get("result"), dict)
                    and data.get("key") == task.key and "trim" in data["result"]):
                why = "damaged (not a task file of this study: no key or result)"
            elif data.get("manifest") != self.manifest:
                why = _difference(data.get("manifest") or {}, self.manifest)
            elif data.get("task") != task.spec():  # e.g. written before the lateral analysis
                why = f"stale: task {data.get('task')}, this run {task.spec()}"
        if why is None:
            return data["result"]
        self.warn(f"{path}: {why}; recomputing it")
        return None

    def save(self, task: StudyTask, result: dict[str, Any]) -> dict[str, Any]:
        """Write a finished task at once; returns the result as read back from its JSON (the
        same numbers a resumed run reads)."""
        text = json.dumps({"key": task.key, "task": task.spec(), "manifest": self.manifest,
                           "result": result}, indent=1)
        write_atomic(self.path(task), text)
        return json.loads(text)["result"]


__all__ = ["MANIFEST", "TaskStore", "model_fingerprint", "study_manifest", "write_atomic"]
