"""The inputs of a batch: scenario files, folders of them, and generated random fields.

An input is one of

* a scenario file (``.yaml``, ``.yml`` or ``.json``);
* a folder: every scenario file directly inside it, in name order (not its subfolders);
* a generator spec ``random:N_OBSTACLES:SEED_FROM-SEED_TO`` (or ``random:N_OBSTACLES:SEED``):
  :func:`flatpush.scenario.fields.random_field` for each seed of the inclusive range.

:func:`resolve_inputs` turns them into :class:`BatchInput` items, read and validated in
the process that runs the batch: each carries the scenario's data, never a solver, so it
pickles to any worker. A file that cannot be read or is not a valid scenario is an item
too, with its error: it becomes a row of the table, it does not stop the batch. A path
that does not exist or a malformed generator spec is a usage error
(:class:`~flatpush.errors.InvalidInputError`), raised before anything is written.
"""

from __future__ import annotations

import hashlib
import json
import os
import re
from collections import Counter
from collections.abc import Iterable, Mapping
from dataclasses import dataclass
from pathlib import Path
from typing import Any

from .._version import __version__
from ..errors import InvalidInputError

__all__ = [
    "GENERATOR_FORM",
    "RESERVED_NAMES",
    "SCENARIO_SUFFIXES",
    "BatchInput",
    "parse_generator",
    "resolve_inputs",
]

#: The form of a generator spec.
GENERATOR_FORM = "random:N_OBSTACLES:SEED_FROM-SEED_TO"
#: The suffixes of scenario files, as a folder is searched for them.
SCENARIO_SUFFIXES = (".yaml", ".yml", ".json")
#: Names in the output folder that no input's folder may take.
RESERVED_NAMES = frozenset({"results.parquet", "results.csv"})

_INTEGER = re.compile(r"^[0-9]+$")
_UNSAFE = re.compile(r"[^A-Za-z0-9._+-]+")


@dataclass(frozen=True)
class BatchInput:
    """One input of a batch, read: its name in the table and on disk, and its data.

    Attributes
    ----------
    scenario : str
        The input as the table names it: the file's path, or ``random:N:SEED``.
    name : str
        Its folder under the batch's output folder.
    data : mapping or None
        The scenario mapping as read (a file's contents, a field's fields); None when the
        input is not a valid scenario.
    content : str
        What the input's hash is taken of: the scenario's canonical JSON
        (:meth:`flatpush.scenario.Scenario.to_dict`, keys sorted), or for an invalid
        file its error and the SHA-256 of its bytes.
    error : str or None
        Why the input is not a valid scenario (the loader's message), else None.
    """

    scenario: str
    name: str
    data: Mapping[str, Any] | None
    content: str
    error: str | None = None

    def digest(self, options: Mapping[str, Any]) -> str:
        """The SHA-256 of the input's content, the batch's ``options`` and flatpush's version:
        a batch skips an input whose folder records the same digest."""
        doc = {"content": self.content, "options": dict(options), "flatpush_version": __version__}
        return hashlib.sha256(json.dumps(doc, sort_keys=True).encode("utf-8")).hexdigest()


def parse_generator(spec: str) -> tuple[int, range]:
    """The obstacle count and the seeds of a generator spec.

    Parameters
    ----------
    spec : str
        ``random:N_OBSTACLES:SEED_FROM-SEED_TO`` (inclusive) or ``random:N_OBSTACLES:SEED``.

    Returns
    -------
    n_obstacles : int
    seeds : range

    Raises
    ------
    InvalidInputError
        Naming the field that is wrong and the expected form.

    Examples
    --------
    >>> parse_generator("random:16:0-99")
    (16, range(0, 100))
    >>> parse_generator("random:4:7")
    (4, range(7, 8))
    >>> parse_generator("random:4:9-2")
    Traceback (most recent call last):
        ...
    flatpush.errors.InvalidInputError: random:4:9-2: SEED_FROM-SEED_TO: expected SEED_FROM <= SEED_TO, got 9-2 (the form is random:N_OBSTACLES:SEED_FROM-SEED_TO or random:N_OBSTACLES:SEED)
    """
    form = f"(the form is {GENERATOR_FORM} or random:N_OBSTACLES:SEED)"
    parts = spec.split(":")
    if len(parts) != 3 or parts[0] != "random":
        raise InvalidInputError(f"{spec}: expected a generator spec {GENERATOR_FORM} {form}")
    count, seeds = parts[1], parts[2]
    if not _INTEGER.match(count):
        raise InvalidInputError(f"{spec}: N_OBSTACLES: expected an integer >= 0, got {count!r} {form}")
    bounds = seeds.split("-")
    if len(bounds) > 2 or not all(_INTEGER.match(b) for b in bounds):
        raise InvalidInputError(f"{spec}: SEED_FROM-SEED_TO: expected integers >= 0, got {seeds!r} {form}")
    first, last = int(bounds[0]), int(bounds[-1])
    if first > last:
        raise InvalidInputError(
            f"{spec}: SEED_FROM-SEED_TO: expected SEED_FROM <= SEED_TO, got {seeds} {form}"
        )
    return int(count), range(first, last + 1)


def _canonical(scenario: Any) -> str:
    return json.dumps(scenario.to_dict(), sort_keys=True, separators=(",", ":"))


def _generated(spec: str) -> list[tuple[tuple[object, ...], BatchInput]]:
    from ..scenario.fields import random_field

    try:
        n_obstacles, seeds = parse_generator(spec)
    except InvalidInputError as exc:
        raise InvalidInputError(f"INPUTS: {exc}") from None
    out: list[tuple[tuple[object, ...], BatchInput]] = []
    for seed in seeds:
        scenario = random_field(n_obstacles, seed)
        item = BatchInput(
            scenario=f"random:{n_obstacles}:{seed}",
            name=f"random-{n_obstacles}-{seed}",
            data=dict(scenario.raw),
            content=_canonical(scenario),
        )
        out.append((("random", n_obstacles, seed), item))
    return out


def _read_file(path: Path, shown: str) -> BatchInput:
    from ..scenario import load_scenario

    name = _UNSAFE.sub("_", path.stem) or "scenario"
    try:
        scenario = load_scenario(path)
    except InvalidInputError as exc:
        try:
            fingerprint = hashlib.sha256(path.read_bytes()).hexdigest()
        except OSError:
            fingerprint = "unreadable"
        return BatchInput(shown, name, None, f"invalid {fingerprint}: {exc}", str(exc))
    return BatchInput(shown, name, dict(scenario.raw), _canonical(scenario))


def _files(entry: str) -> list[tuple[tuple[object, ...], BatchInput]]:
    path = Path(entry)
    if path.is_dir():
        found = sorted(p for p in path.iterdir() if p.suffix.lower() in SCENARIO_SUFFIXES and not p.is_dir())
        if not found:
            raise InvalidInputError(
                f"INPUTS: {entry}: expected a folder with scenario files "
                f"({', '.join('*' + s for s in SCENARIO_SUFFIXES)}), found none"
            )
        return [(("file", os.path.realpath(p)), _read_file(p, str(p))) for p in found]
    if path.exists():
        return [(("file", os.path.realpath(path)), _read_file(path, entry))]
    raise InvalidInputError(
        f"INPUTS: {entry}: no such file or folder (expected a scenario file, a folder of them, "
        f"or {GENERATOR_FORM})"
    )


def _named(items: list[BatchInput]) -> list[BatchInput]:
    """``items`` with each folder name made unique: a name that two inputs share (or that
    the table's files take) gets a suffix from the input's own string, which does not
    depend on the order of the inputs."""
    counts = Counter(item.name for item in items)
    out = []
    for item in items:
        name = item.name
        if name.startswith("."):
            name = "_" + name[1:]
        if counts[item.name] > 1 or name in RESERVED_NAMES:
            name = f"{name}-{hashlib.sha256(item.scenario.encode('utf-8')).hexdigest()[:8]}"
        out.append(BatchInput(item.scenario, name, item.data, item.content, item.error))
    return out


def resolve_inputs(inputs: Iterable[str | os.PathLike[str]]) -> list[BatchInput]:
    """Read every input of a batch, in the order given (a folder's files in name order).

    The same file reached twice (given and in a given folder) or the same field counts once.

    Parameters
    ----------
    inputs : iterable of str or path-like
        Scenario files, folders of them, generator specs.

    Returns
    -------
    list of BatchInput

    Raises
    ------
    InvalidInputError
        When there are no inputs, a path does not exist, a folder holds no scenario file
        or a generator spec is malformed.
    """
    entries = [os.fspath(entry) for entry in inputs]
    if not entries:
        raise InvalidInputError(
            f"INPUTS: expected scenario files, folders of them or {GENERATOR_FORM}, got none"
        )
    seen: set[tuple[object, ...]] = set()
    items: list[BatchInput] = []
    for entry in entries:
        found = _generated(entry) if entry.startswith("random:") else _files(entry)
        for key, item in found:
            if key not in seen:
                seen.add(key)
                items.append(item)
    return _named(items)
