"""The public API: what ``import flatpush`` offers is its stub's list, and docs/api.md's
first part documents exactly that list."""

from __future__ import annotations

import importlib
import re
import subprocess
import sys
from pathlib import Path

import flatpush as fp
from flatpush._lazy import stub_exports

ROOT = Path(__file__).resolve().parent.parent
API_PAGE = ROOT / "docs" / "api.md"
TOP, SUBPACKAGES = "## From `flatpush`", "## From the subpackages"


def _documented(text: str) -> list[str]:
    """The dotted paths of the page's ``::: path`` entries."""
    return re.findall(r"^::: ([\w.]+)$", text, flags=re.MULTILINE)


def _resolve(path: str) -> object:
    module, _, name = path.rpartition(".")
    return getattr(importlib.import_module(module), name)


def test_all_is_the_stub_list_and_every_name_imports() -> None:
    stub = stub_exports(Path(fp.__file__).with_suffix(".pyi"))
    assert fp.__all__ == sorted(stub)
    for name, module in stub.items():
        value = getattr(fp, name)
        assert value is getattr(importlib.import_module(module, "flatpush"), name), name


def test_the_api_page_documents_exactly_the_top_level_names() -> None:
    """Every entry of the first part is ``flatpush.<name>`` (the same object), and every
    public name but the version has its entry there; the second part's entries import from
    the paths they give."""
    text = API_PAGE.read_text(encoding="utf-8")
    top, rest = text.split(SUBPACKAGES)
    assert TOP in top
    names = []
    for path in _documented(top):
        name = path.rpartition(".")[2]
        assert getattr(fp, name) is _resolve(path), path
        names.append(name)
    assert len(names) == len(set(names))
    assert sorted(names) == sorted(set(fp.__all__) - {"__version__"})
    for path in _documented(rest):
        _resolve(path)


def test_the_names_promised_to_users_are_there() -> None:
    """The nouns and verbs of the front door: scenario, plan, replan, execute, batch, the
    model types, Plan, Trajectory, Verdict."""
    for name in ("load_scenario", "Scenario", "plan", "replan", "execute", "batch", "SliderPusher"):
        assert name in fp.__all__, name
    for name in ("ConvexPolygon", "Plan", "Trajectory", "Verdict"):
        assert isinstance(getattr(fp, name), type), name


def test_import_flatpush_stays_light() -> None:
    """``import flatpush`` loads none of the solvers or plotting libraries."""
    code = "import sys, flatpush; print(sorted({m.split('.')[0] for m in sys.modules} & {'scipy', 'casadi', 'shapely', 'matplotlib', 'daqp', 'piqp'}))"
    out = subprocess.run([sys.executable, "-c", code], capture_output=True, text=True, check=True)
    assert out.stdout.strip() == "[]"
