"""Checkpoints: everything needed to continue a run so that it gives bitwise the same results.

Format (documented in docs/robustness.md): a NumPy ``.npz`` archive, read with ``allow_pickle=False`` —
no pickles. Arrays: ``q``, ``v`` [n_dofs]; ``extra__NAME`` for each scheme-specific state array;
``reactions`` [n_nodes, 3] (optional); ``iterations`` [4] (steps done, Newton iterations in total, the most
in one step, those of the last step). A JSON string ``meta`` holds the format name and version, the step,
the time, the accounting sums, the run settings (integrator, its parameters, dt, t_start, t_end, the number
of steps, save_every, the Newton options, the package version and the caller's ``inputs``), a fingerprint
of the model in named parts, and ``sha256``: the digest of everything else in the archive, checked on load.
Files are written to a temporary name and renamed, so a crash never leaves a half-written checkpoint.
"""

from __future__ import annotations

import hashlib
import json
import math
import os
from dataclasses import dataclass, field
from pathlib import Path

import numpy as np

__all__ = ["Checkpoint", "CHECKPOINT_FORMAT", "CHECKPOINT_VERSION", "model_fingerprint", "changed_entries"]

CHECKPOINT_FORMAT = "reissner-checkpoint"
CHECKPOINT_VERSION = 2


def _digest(*items) -> str:
    """sha256 of arrays (dtype, shape and bytes) and of the ``repr`` of anything else (exact for floats)."""
    h = hashlib.sha256()
    for item in items:
        if isinstance(item, np.ndarray):
            a = np.ascontiguousarray(item)
            h.update(f"{a.dtype}{a.shape}".encode())
            h.update(a.tobytes())
        else:
            h.update(repr(item).encode())
        h.update(b"\0")
    return h.hexdigest()


def model_fingerprint(assembly) -> dict[str, str]:
    """sha256 digests of what defines the discrete model, one per named part: ``discretisation``
    (geometry, sections, dofs, constraints, masses), ``loads`` (their components and the assembled dead
    loads), ``time_functions`` (of loads, follower loads and prescribed motions, with the prescribed
    values), ``springs`` and ``initial_state`` (q0, v0)."""
    model = assembly.model
    e = assembly.elements
    groups = getattr(assembly, "groups", ())
    disc = [
        model.reference_positions,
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
        *[a for g in groups for a in (g.dofs, g.weight, g.theta0, g.EA, g.GA, g.EI, g.rhoA, g.rhoI)],
    ]
    loads = [
        assembly.gravity_force,
        assembly.reference_load(),
        [(ld.node, tuple(ld.components)) for ld in model.loads],
        [(ld.member, tuple(ld.components)) for ld in model.distributed_loads],
        [(ld.node, tuple(ld.components)) for ld in model.follower_loads],
    ]
    every_load = [*model.loads, *model.distributed_loads, *model.follower_loads]
    time_functions = [
        [ld.time_function.to_dict() for ld in every_load],
        [(p.node, p.dof, p.value, p.time_function.to_dict()) for p in model.prescribed],
    ]
    springs = [
        list(model.springs),
        *[a for sp in getattr(assembly, "spring_groups", ()) for a in (sp.dofs, sp.stiffness_matrix)],
    ]
    q0, v0 = model.initial_state()
    return {
        "discretisation": _digest(*disc),
        "loads": _digest(*loads),
        "time_functions": _digest(*time_functions),
        "springs": _digest(*springs),
        "initial_state": _digest(np.asarray(q0), np.asarray(v0)),
    }


def changed_entries(old, new, path: str = "") -> list[str]:
    """The key paths (``a.b[2].c``) at which two JSON-like values differ; floats compare exactly."""
    if isinstance(old, dict) and isinstance(new, dict):
        out = []
        for k in sorted(set(old) | set(new), key=str):
            sub = f"{path}.{k}" if path else str(k)
            if k not in old or k not in new:
                out.append(sub)
            else:
                out.extend(changed_entries(old[k], new[k], sub))
        return out
    if isinstance(old, list | tuple) and isinstance(new, list | tuple):
        if len(old) != len(new):
            return [path or "(value)"]
        out = []
        for i, (a, b) in enumerate(zip(old, new, strict=True)):
            out.extend(changed_entries(a, b, f"{path}[{i}]"))
        return out
    return [] if _same(old, new) else [path or "(value)"]


def _same(a, b) -> bool:
    if isinstance(a, float) and isinstance(b, float) and math.isnan(a) and math.isnan(b):
        return True
    return a == b


def _show(value) -> str:
    text = json.dumps(value, sort_keys=True, default=str)
    return text if len(text) <= 80 else text[:77] + "..."


def _content_hash(meta: dict, arrays: dict[str, np.ndarray]) -> str:
    """sha256 of the meta (canonical JSON, without its ``sha256``) and of every array (name, dtype, shape,
    bytes) in name order."""
    h = hashlib.sha256()
    body = {k: v for k, v in meta.items() if k != "sha256"}
    h.update(json.dumps(body, sort_keys=True).encode())
    for name in sorted(arrays):
        a = np.ascontiguousarray(arrays[name])
        h.update(f"\0{name}{a.dtype.str}{a.shape}\0".encode())
        h.update(a.tobytes())
    return h.hexdigest()


@dataclass
class Checkpoint:
    """The state after ``step`` steps (time ``t``, s) and the running sums of the accounting (J).

    ``settings``: the run settings it belongs to (see :func:`reissner.simulate`); ``fingerprint``: the
    named digests of :func:`model_fingerprint`."""

    step: int
    t: float
    q: np.ndarray
    v: np.ndarray
    extra: dict = field(default_factory=dict)
    sums: dict = field(default_factory=dict)
    settings: dict = field(default_factory=dict)
    fingerprint: dict = field(default_factory=dict)
    reactions: np.ndarray | None = None
    iterations: np.ndarray = field(default_factory=lambda: np.zeros(4, dtype=np.int64))

    def _arrays(self) -> dict[str, np.ndarray]:
        arrays = {
            "q": np.asarray(self.q),
            "v": np.asarray(self.v),
            "iterations": np.asarray(self.iterations, dtype=np.int64),
        }
        for k, val in self.extra.items():
            arrays[f"extra__{k}"] = np.asarray(val)
        if self.reactions is not None:
            arrays["reactions"] = np.asarray(self.reactions)
        return arrays

    def save(self, path: str | Path) -> Path:
        """Write atomically to ``path`` (``.npz``): a temporary file of this process, fsynced, renamed."""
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
        arrays = self._arrays()
        meta = json.loads(json.dumps(meta))  # the form load() sees, so that the hash matches
        meta["sha256"] = _content_hash(meta, arrays)
        tmp = path.with_name(f"{path.name}.{os.getpid()}.tmp")
        try:
            with open(tmp, "wb") as fh:
                np.savez(fh, meta=np.array(json.dumps(meta)), **arrays)
                fh.flush()
                os.fsync(fh.fileno())
            os.replace(tmp, path)
        finally:
            tmp.unlink(missing_ok=True)
        return path

    @classmethod
    def load(cls, path: str | Path) -> Checkpoint:
        """Read a checkpoint and check its integrity (the stored sha256 of its contents, finite values,
        array ranks); ValueError names the file and what is wrong."""
        path = Path(path)
        try:
            with np.load(path, allow_pickle=False) as data:
                meta = json.loads(str(data["meta"]))
                arrays = {k: data[k] for k in data.files if k != "meta"}
        except FileNotFoundError:
            raise ValueError(f"{path}: no checkpoint file there") from None
        except (OSError, ValueError, KeyError, EOFError) as exc:
            raise ValueError(f"{path}: not a readable reissner checkpoint ({exc})") from None
        if not isinstance(meta, dict):
            raise ValueError(f"{path}: not a readable reissner checkpoint (its meta is not a table)")
        if meta.get("format") != CHECKPOINT_FORMAT or meta.get("version") != CHECKPOINT_VERSION:
            raise ValueError(
                f"{path}: format {meta.get('format')!r} version {meta.get('version')!r}; "
                f"this reissner reads {CHECKPOINT_FORMAT!r} version {CHECKPOINT_VERSION}"
            )
        if meta.get("sha256") != _content_hash(meta, arrays):
            raise ValueError(
                f"{path}: integrity check failed: the sha256 of its contents differs from the one stored "
                "with them (the file was altered or damaged); it cannot be resumed from"
            )
        try:
            ckpt = cls(
                step=int(meta["step"]),
                t=float(meta["t"]),
                q=arrays["q"],
                v=arrays["v"],
                extra={k[len("extra__") :]: v for k, v in arrays.items() if k.startswith("extra__")},
                sums=dict(meta["sums"]),
                settings=dict(meta["settings"]),
                fingerprint=dict(meta["fingerprint"]),
                reactions=arrays.get("reactions"),
                iterations=arrays["iterations"],
            )
        except (KeyError, TypeError, ValueError) as exc:
            raise ValueError(
                f"{path}: not a complete reissner checkpoint (entry {exc} missing or bad)"
            ) from None
        problems = ckpt._problems()
        if problems:
            raise ValueError(f"{path}: not a valid checkpoint: {'; '.join(problems)}")
        return ckpt

    def _problems(self) -> list[str]:
        """What makes this checkpoint unusable on its own (non-finite values, wrong ranks)."""
        out = []
        if not math.isfinite(self.t):
            out.append(f"time t = {self.t!r} is not finite")
        if self.step < 0:
            out.append(f"step {self.step} < 0")
        for name, value in self.sums.items():
            if not isinstance(value, int | float) or not math.isfinite(value):
                out.append(f"sum {name!r} = {value!r} is not a finite number")
        for name, a in self._arrays().items():
            if a.dtype.kind not in "fiu":
                out.append(f"array {name!r} has dtype {a.dtype}, not numbers")
            elif not np.all(np.isfinite(a)):
                out.append(f"array {name!r} holds {int(np.sum(~np.isfinite(a)))} non-finite values")
        for name in ("q", "v"):
            if np.ndim(getattr(self, name)) != 1:
                out.append(f"array {name!r} has shape {np.shape(getattr(self, name))}, not [n_dofs]")
        if np.shape(self.iterations) != (4,):
            out.append(f"array 'iterations' has shape {np.shape(self.iterations)}, not [4]")
        return out

    def check_inputs(self, inputs: dict) -> None:
        """ValueError naming the entries of ``settings["inputs"]`` (a caller's description of its inputs,
        e.g. the normalised model file) that differ from ``inputs``."""
        changed = changed_entries(self.settings.get("inputs", {}), json.loads(json.dumps(inputs)))
        if changed:
            shown = ", ".join(changed[:8]) + (f" and {len(changed) - 8} more" if len(changed) > 8 else "")
            raise ValueError(f"cannot resume: the checkpoint was made with other inputs; changed: {shown}")

    def check_run(self, settings: dict, fingerprint: dict, like, reactions_shape, n_steps: int) -> None:
        """ValueError unless this checkpoint belongs to the run of ``settings`` and ``fingerprint``, with
        arrays shaped like the State ``like`` (q, v and each ``extra`` array) and ``reactions_shape``."""
        settings = json.loads(json.dumps(settings))
        for key in sorted(set(settings) | set(self.settings)):
            if key == "inputs":
                continue
            old, new = self.settings.get(key), settings.get(key)
            changed = changed_entries(old, new, key)
            if changed:
                where = ", ".join(changed)
                raise ValueError(
                    f"cannot resume: the checkpoint was made with {key} = {_show(old)}, this run has "
                    f"{key} = {_show(new)} (changed: {where})"
                )
        self.check_inputs(settings.get("inputs", {}))
        parts = [
            k
            for k in sorted(set(fingerprint) | set(self.fingerprint))
            if self.fingerprint.get(k) != fingerprint.get(k)
        ]
        if parts:
            raise ValueError(
                f"cannot resume: the checkpoint was made for a different model (its {', '.join(parts)} "
                "differ)"
            )
        if not 0 <= self.step <= n_steps:
            raise ValueError(f"cannot resume: checkpoint step {self.step} outside 0..{n_steps}")
        expected = {"q": np.shape(like.q), "v": np.shape(like.v)}
        expected.update({f"extra__{k}": np.shape(a) for k, a in like.extra.items()})
        got = {k: a.shape for k, a in self._arrays().items() if k not in ("iterations", "reactions")}
        if self.reactions is not None and reactions_shape is not None:
            expected["reactions"], got["reactions"] = tuple(reactions_shape), np.shape(self.reactions)
        for name in sorted(set(expected) | set(got)):
            if name not in got:
                raise ValueError(
                    f"cannot resume: the checkpoint lacks array {name!r}, which this run's scheme state "
                    "holds (a checkpoint of another scheme, or of an older reissner); run again without "
                    "resuming"
                )
            if expected.get(name) != got[name]:
                raise ValueError(
                    f"cannot resume: checkpoint array {name!r} has shape {got[name]}, this run needs "
                    f"{expected.get(name)}"
                )
