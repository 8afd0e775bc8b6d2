"""Checkpoints: everything needed to continue a run so that it gives bitwise the same results.

Format (documented in docs/robustness.md): a NumPy ``.npz`` archive, read with ``allow_pickle=False`` —
no pickles. Arrays: ``q``, ``v`` [n_dofs]; ``extra__NAME`` for each scheme-specific state array;
``reactions`` [n_nodes, 3] (optional); ``iterations`` [4] (steps done, Newton iterations in total, the most
in one step, those of the last step). A JSON
string ``meta`` holds the format name and version, the step, the time, the accounting sums, the run
settings (integrator, its parameters, dt, t_start, t_end, save_every) and a fingerprint of the model.
Files are written to a temporary name and renamed, so a crash never leaves a half-written checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Checkpoint", "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "model_fingerprint"]

CHECKPOINT_FORMAT = "reissner-checkpoint"
CHECKPOINT_VERSION = 1


def model_fingerprint(assembly) -> str:
    """sha256 of the arrays that define the discrete model (geometry, sections, dofs, loads, masses)."""
    h = hashlib.sha256()
    e = assembly.elements
    for arr in (
        assembly.model.reference_positions,
        e.dofs,
        e.length,
        e.theta0,
        e.EA,
        e.GA,
        e.EI,
        e.rhoA,
        e.rhoI,
        assembly.constrained,
        assembly.point_mass,
        assembly.gravity_force,
        assembly.reference_load(),
        *[a for g in getattr(assembly, "groups", ()) for a in (g.dofs, g.weight, g.theta0, g.EA, g.GA)],
        *[a for g in getattr(assembly, "groups", ()) for a in (g.EI, g.rhoA, g.rhoI)],
        *[a for sp in getattr(assembly, "spring_groups", ()) for a in (sp.dofs, sp.stiffness_matrix)],
    ):
        a = np.ascontiguousarray(arr)
        h.update(str(a.dtype).encode() + str(a.shape).encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass
class Checkpoint:
    """The state after ``step`` steps (time ``t``, s) and the running sums of the accounting (J)."""

    step: int
    t: float
    q: np.ndarray
    v: np.ndarray
    extra: dict = field(default_factory=dict)
    sums: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    fingerprint: str = ""
    reactions: np.ndarray | None = None
    iterations: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype=np.int64))

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (``.npz``)."""
        path = Path(path)
        meta = {
            "format": CHECKPOINT_FORMAT,
            "version": CHECKPOINT_VERSION,
            "step": int(self.step),
            "t": float(self.t),
            "sums": {k: float(v) for k, v in self.sums.items()},
            "settings": self.settings,
            "fingerprint": self.fingerprint,
        }
        arrays = {"q": self.q, "v": self.v, "iterations": np.asarray(self.iterations, dtype=np.int64)}
        for k, val in self.extra.items():
            arrays[f"extra__{k}"] = np.asarray(val)
        if self.reactions is not None:
            arrays["reactions"] = self.reactions
        tmp = path.with_name(path.name + ".tmp")
        with open(tmp, "wb") as fh:
            np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
            fh.flush()
            os.fsync(fh.fileno())
        os.replace(tmp, path)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        """Read a checkpoint; ValueError names the file and what is wrong."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {k: data[k] for k in data.files if k != "meta"}
        except FileNotFoundError:
            raise ValueError(f"{path}: no checkpoint file there") from None
        except (OSError, ValueError, KeyError) as exc:
            raise ValueError(f"{path}: not a readable reissner checkpoint ({exc})") from None
        if meta.get("format") != CHECKPOINT_FORMAT or meta.get("version") != CHECKPOINT_VERSION:
            raise ValueError(
                f"{path}: format {meta.get('format')!r} version {meta.get('version')!r}; "
                f"this reissner reads {CHECKPOINT_FORMAT!r} version {CHECKPOINT_VERSION}"
            )
        extra = {k[len("extra__") :]: v for k, v in arrays.items() if k.startswith("extra__")}
        return cls(
            step=int(meta["step"]),
            t=float(meta["t"]),
            q=arrays["q"],
            v=arrays["v"],
            extra=extra,
            sums=meta["sums"],
            settings=meta["settings"],
            fingerprint=meta["fingerprint"],
            reactions=arrays.get("reactions"),
            iterations=arrays.get("iterations", np.zeros(4, dtype=np.int64)),
        )
