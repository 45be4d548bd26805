"""Packaging (issue 25, item 13): the core installs the core, studies and the symbolic
oracle come with extras (an error names the extra when one is missing), the test extra
brings what the tests import and not the docs extra, the README's set-up commands do
the whole set-up, and the metadata files hold no placeholder."""

from __future__ import annotations

import ast
import json
import re
import subprocess
import sys
from importlib import metadata
from pathlib import Path

import pytest
from packaging.requirements import Requirement

try:
    import tomllib
except ModuleNotFoundError:  # Python 3.10
    import tomli as tomllib

ROOT = Path(__file__).resolve().parents[1]
PROJECT = tomllib.loads((ROOT / "pyproject.toml").read_text())["project"]
STUDY_AND_ORACLE = ("dask", "distributed", "optuna", "pandas", "pyarrow", "sympy")


def _name(req: str | Requirement) -> str:
    """The normalised name of a requirement or distribution (PEP 503)."""
    name = req.name if isinstance(req, Requirement) else req
    return re.sub(r"[-_.]+", "-", name).lower()


def _own_extras(extras: tuple[str, ...]) -> set[str]:
    """The extras of rmin_pin that ``extras`` pull, themselves included (self-references)."""
    todo, seen = list(extras), set()
    while todo:
        e = todo.pop()
        if e in seen:
            continue
        seen.add(e)
        for req in PROJECT["optional-dependencies"][e]:
            r = Requirement(req)
            if _name(r) == "rmin-pin":
                todo += sorted(r.extras)
    return seen


def _requirements(extras: tuple[str, ...], all_markers: bool = False) -> list[Requirement]:
    """The direct requirements of ``rmin_pin[extras]`` (core included): this Python's,
    or those of every Python (``all_markers``)."""
    reqs = [Requirement(r) for r in PROJECT["dependencies"]]
    for e in _own_extras(extras):
        reqs += [Requirement(r) for r in PROJECT["optional-dependencies"][e]]
    return [r for r in reqs if _name(r) != "rmin-pin"
            and (all_markers or r.marker is None or r.marker.evaluate())]


def _module_distributions() -> dict[str, set[str]]:
    """Top-level module -> the installed distributions holding it, read from their file
    lists (also under ``cmeel.prefix/.../site-packages``, where ``pin`` puts ``pinocchio``)."""
    out: dict[str, set[str]] = {}
    for dist in metadata.distributions():
        name = _name(dist.metadata["Name"])
        for f in dist.files or ():
            parts = str(f).split("/")
            if "site-packages" in parts:
                parts = parts[parts.index("site-packages") + 1:]
            if not parts or parts[0].endswith((".dist-info", ".egg-info", ".pth")):
                continue
            top = parts[0].removesuffix(".py").split(".")[0] if len(parts) == 1 else parts[0]
            if top and top.isidentifier():
                out.setdefault(top, set()).add(name)
    return out


def _installed_closure(reqs: list[Requirement]) -> set[str]:
    """The installed distributions the requirements pull, recursively."""
    todo = [(_name(r), tuple(sorted(r.extras))) for r in reqs]
    seen: set[str] = set()
    while todo:
        name, extras = todo.pop()
        key = f"{name}{list(extras)}"
        if key in seen:
            continue
        seen.add(key)
        try:
            dist = metadata.distribution(name)
        except metadata.PackageNotFoundError:
            continue
        for text in dist.requires or ():
            r = Requirement(text)
            env = [{"extra": e} for e in extras] or [{"extra": ""}]
            if r.marker is None or any(r.marker.evaluate(e) for e in env):
                todo.append((_name(r), tuple(sorted(r.extras))))
    return {k.split("[")[0] for k in seen}


def _third_party_imports() -> dict[str, set[str]]:
    """Top-level modules imported by src/, tests/, benchmarks/ and the notebooks, and
    the strings given to ``pytest.importorskip``: module -> where."""
    sources = [(p, p.read_text()) for d in ("src", "tests", "benchmarks")
               for p in (ROOT / d).rglob("*.py")]
    for nb in (ROOT / "notebooks").glob("*.ipynb"):
        cells = json.loads(nb.read_text())["cells"]
        code = "\n".join("".join(c["source"]) for c in cells if c["cell_type"] == "code")
        code = "\n".join(ln for ln in code.splitlines() if not ln.lstrip().startswith("%!"[0]))
        sources.append((nb, code))
    local = {p.stem for d in ("tests", "benchmarks") for p in (ROOT / d).glob("*.py")}
    local |= {"tests", "benchmarks"}  # the project's own folders, imported as packages
    found: dict[str, set[str]] = {}
    for path, text in sources:
        for node in ast.walk(ast.parse(text)):
            if isinstance(node, ast.Import):
                names = [a.name for a in node.names]
            elif isinstance(node, ast.ImportFrom) and node.level == 0 and node.module:
                names = [node.module]
            elif (isinstance(node, ast.Call) and getattr(node.func, "attr", "") == "importorskip"
                  and node.args and isinstance(node.args[0], ast.Constant)):
                names = [str(node.args[0].value)]
            else:
                continue
            for name in names:
                top = name.split(".")[0]
                if top not in sys.stdlib_module_names and top not in local | {"rmin_pin"}:
                    found.setdefault(top, set()).add(path.relative_to(ROOT).parts[0])
    return found


def test_core_dependencies_are_the_core():
    core = {_name(Requirement(r)) for r in PROJECT["dependencies"]}
    assert core == {"pin", "numpy", "scipy", "matplotlib", "yourdfpy", "meshcat", "tqdm",
                    "tomli-w", "pyyaml", "tomli",
                    "numba"}  # the compiled contact and KKT kernels (impact, statics)
    extras = PROJECT["optional-dependencies"]
    assert {_name(Requirement(r)) for r in extras["study"]} == {
        "dask", "pandas", "pyarrow", "optuna"}
    assert {_name(Requirement(r)) for r in extras["oracle"]} == {"sympy"}
    assert _own_extras(("report",)) == {"report", "study", "oracle"}


def test_test_extra_pulls_what_tests_import_and_not_the_docs():
    assert "docs" not in _own_extras(("test",))
    assert "mkdocs" not in {_name(r) for r in _requirements(("test",))}
    reqs = _requirements(("test",), all_markers=True)
    provided = _installed_closure(reqs) | {_name(r) for r in reqs}
    modules = _module_distributions()
    missing = {}
    for module, where in _third_party_imports().items():
        if module in ("mkdocs", "mkdocstrings"):  # the docs build test: the docs extra
            assert where == {"tests"}
            continue
        dists = modules.get(module) or {_name(module)}  # not installed: named as imported
        if not dists & provided:
            missing[module] = (sorted(dists), sorted(where))
    assert not missing, f"imported but not pulled by rmin_pin[test]: {missing}"


def test_readme_commands_install_the_main_jobs_extra_and_the_tests():
    readme = (ROOT / "README.md").read_text()
    block = re.search(r"```bash\n(.*?)```", readme, re.S).group(1).splitlines()
    first = re.fullmatch(r'pip install -e "\.\[([\w,]+)\]" && rmin-pin report --out report',
                         block[0])
    second = re.fullmatch(r'pip install -e "\.\[([\w,]+)\]" && python -m pytest -q', block[1])
    assert first and second, block
    assert "report" in _own_extras(tuple(first.group(1).split(",")))
    assert {"test", "docs"} <= _own_extras(tuple(second.group(1).split(",")))
    ci = (ROOT / ".ci" / "run").read_text()
    assert f'pip install -q -e ".[{second.group(1)}]"' in ci


def test_metadata_files_hold_no_placeholder():
    mkdocs = (ROOT / "mkdocs.yml").read_text()
    assert not re.search(r"^repo_url:\s*(\"\"|'')?\s*$", mkdocs, re.M)
    cff = (ROOT / "CITATION.cff").read_text()
    assert 'title: "Experimental Safety Analysis of R-Min, an Underactuated Parallel Robot"' in cff
    assert "full title at" not in cff and "et al." not in cff
    assert 'doi: "10.1115/1.4056765"' in cff


BLOCK = f"""
import sys
class _Absent:
    def find_spec(self, name, path=None, target=None):
        if name.split(".")[0] in {STUDY_AND_ORACLE!r}:
            raise ModuleNotFoundError(f"No module named {{name!r}}", name=name)
sys.meta_path.insert(0, _Absent())
"""


def _without_extras(code: str) -> subprocess.CompletedProcess:
    return subprocess.run([sys.executable, "-c", BLOCK + code], capture_output=True,
                          text=True, timeout=300)


def test_the_core_runs_without_the_extras_and_names_them_when_needed():
    run = _without_extras("""
import importlib, pkgutil
import rmin_pin
from rmin_pin.errors import MissingExtraError
robot = rmin_pin.load("rmin")
eq = rmin_pin.forward_geometrico_static(robot, [-2.2532, -0.8884])
assert eq.stable
skipped = []
for m in pkgutil.walk_packages(rmin_pin.__path__, "rmin_pin."):
    if m.name.endswith("__main__"):
        continue
    try:
        importlib.import_module(m.name)
    except MissingExtraError as exc:
        skipped.append((m.name, str(exc)))
print(skipped)
from rmin_pin.executor import scheduler_address
try:
    scheduler_address()
except MissingExtraError as exc:
    print("study:", exc)
""")
    assert run.returncode == 0, run.stderr[-3000:]
    lines = run.stdout.splitlines()
    skipped = eval(lines[0])  # noqa: S307 - our own subprocess's repr of a list
    assert [m for m, _ in skipped] == ["rmin_pin.dynamics.lagrange"]
    assert "sympy is not installed" in skipped[0][1] and "'rmin_pin[oracle]'" in skipped[0][1]
    assert lines[1].startswith("study: dask is not installed") and "rmin_pin[study]" in lines[1]


@pytest.mark.parametrize("argv, extra", [
    (["stop-study", "--robot", "rmin", "--angles", "10", "--out", "{tmp}/s"], "study"),
    (["impact-study", "--out", "{tmp}/i"], "study"),
    (["explore", "--robot", "rmin", "--vary", "spring.stiffness=50:400:3", "--metrics",
      "workspace", "--out", "{tmp}/e"], "study"),
])
def test_the_cli_names_the_missing_extra(tmp_path, argv, extra):
    argv = [a.format(tmp=tmp_path) for a in argv]
    run = _without_extras(f"import sys; from rmin_pin.cli import main; sys.exit(main({argv!r}))")
    assert run.returncode != 0
    assert f"rmin_pin[{extra}]" in run.stderr and "Traceback" not in run.stderr, run.stderr
