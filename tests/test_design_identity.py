"""A designer's own design is first-class (issue 25, items 1, 2, 10, 12) and its name is
a label, never a path nor HTML (issue 26, findings 9, 10): one test per finding."""

from __future__ import annotations

import dataclasses
import hashlib
import json
import re
import warnings
from pathlib import Path

import matplotlib
import numpy as np
import pytest

import rmin_pin
from rmin_pin.cli import main
from rmin_pin.errors import DesignMismatchError, ParameterError
from rmin_pin.robots.design_file import design_toml, read_design, write_design
from rmin_pin.robots.keys import LengthChangeWarning, design_keys, with_overrides
from rmin_pin.robots.naming import file_stem
from rmin_pin.robots.registry import robot_parameters

matplotlib.use("Agg")

RMIN = robot_parameters("rmin")


def _edit(path: Path, **values: str) -> None:
    """Edit ``key = value`` lines of a design file as a user would (first match)."""
    text = path.read_text()
    for key, value in values.items():
        text, n = re.subn(rf"^{key} = .*$", f"{key} = {value}", text, count=1, flags=re.M)
        assert n == 1, key
    path.write_text(text)


# ------------------------------------------------------------------ item 1: identity
def test_an_edited_builtin_file_is_named_after_its_source_and_its_hash(tmp_path):
    path = write_design(RMIN, tmp_path / "my.toml")
    assert read_design(path).name == "rmin"  # unchanged: the built-in itself
    _edit(path, stiffness="150.0", motor_torque_limit="20.0", free_length="0.09")
    mine = read_design(path)
    assert mine.design_hash != RMIN.design_hash
    assert mine.name == f"rmin-{mine.design_hash[:8]}"
    # in Python the same numbers get the same name
    same = with_overrides(RMIN, {"spring.stiffness": 150.0, "motor_torque_limit": 20.0,
                                 "spring.free_length": 0.09})  # fmt: skip
    assert (same.name, same.design_hash) == (mine.name, mine.design_hash)
    # a name the user sets is kept
    _edit(path, name='"my robot"')
    assert read_design(path).name == "my robot"


def test_a_derived_name_follows_its_hash_when_edited(tmp_path):
    stiff = with_overrides(RMIN, {"spring.stiffness": 200.0})
    path = write_design(stiff, tmp_path / "stiff.toml")
    assert read_design(path).name == stiff.name == f"rmin-{stiff.design_hash[:8]}"
    _edit(path, stiffness="210.0")
    edited = read_design(path)
    assert edited.design_hash != stiff.design_hash
    assert edited.name == f"rmin-{edited.design_hash[:8]}"  # not the old tag
    _edit(path, stiffness="111.2")
    assert read_design(path).name == "rmin"  # the built-in's numbers again
    # a built-in name never stands for other numbers, whatever builds the design
    other = dataclasses.replace(RMIN, motor_torque_limit=20.0)
    assert other.name == f"rmin-{other.design_hash[:8]}"


def test_hashes_are_canonical():
    zero = dataclasses.replace(RMIN, working_mode=dataclasses.replace(RMIN.working_mode,
                                                                      z_max=-0.0))  # fmt: skip
    assert zero.design_hash == RMIN.design_hash
    noisy = with_overrides(RMIN, {"spring.stiffness": 0.1 + 0.2})
    clean = with_overrides(RMIN, {"spring.stiffness": 0.3})
    assert 0.1 + 0.2 != 0.3 and noisy.design_hash == clean.design_hash
    assert noisy.name == clean.name


#: The built-ins' hashes, as computed before design_hash called stored.content_hash
#: (commit 02809e1): the one implementation must not change a stored hash.
BUILTIN_HASHES = {"rmin": "b0a21c0953c23413", "rmin_plus": "acf2a42b2560ee47",
                  "fivebar": "000b9f65116f58d5"}  # fmt: skip


def _reference_hash(design) -> str:
    """The design hash written out independently: every parameter but the name, floats
    to 12 significant digits (-0.0 as 0.0), sorted keys, no spaces, SHA-256."""

    def rounded(v):
        if isinstance(v, float):
            return float(f"{v:.12g}") + 0.0
        if isinstance(v, dict):
            return {k: rounded(x) for k, x in v.items()}
        if isinstance(v, list | tuple):
            return [rounded(x) for x in v]
        return v

    content = {k: v for k, v in dataclasses.asdict(design).items()
               if k != "name" and not (k == "stop" and v is None)}  # fmt: skip
    text = json.dumps(rounded(content), sort_keys=True, separators=(",", ":"))
    return hashlib.sha256(text.encode()).hexdigest()[:16]


def _random_designs(n: int, seed: int = 3):
    rng = np.random.default_rng(seed)
    out = []
    while len(out) < n:
        base = robot_parameters(str(rng.choice(["rmin", "rmin_plus", "fivebar"])))
        floats = sorted(k for k, v in design_keys(base).items() if isinstance(v, float))
        picks = rng.choice(floats, size=3, replace=False)
        overrides = {str(k): design_keys(base)[k] * rng.uniform(0.9, 1.1) for k in picks}
        try:
            out.append(with_overrides(base, overrides, rescale=False))
        except ParameterError:
            continue  # a draw out of the working mode's bounds
    return out


def test_one_content_hash_for_designs_and_stored_records():
    """design_hash is stored.content_hash of the rounded parameters: the built-ins keep
    their hashes, and for them and random designs it agrees with the hash written out
    by hand and with content_hash of the same rounded content."""
    from rmin_pin.robots.parameters import canonical_json
    from rmin_pin.stored import content_hash

    assert {n: robot_parameters(n).design_hash for n in BUILTIN_HASHES} == BUILTIN_HASHES
    designs = [robot_parameters(n) for n in BUILTIN_HASHES] + _random_designs(30)
    assert len({d.design_hash for d in designs}) == len(designs)
    for d in designs:
        assert d.design_hash == _reference_hash(d), d.name
        content = json.loads(canonical_json(dataclasses.asdict(d) | {"name": None}))
        del content["name"]
        if content["stop"] is None:
            del content["stop"]
        assert content_hash(content, 16) == d.design_hash, d.name


def _titles(fig) -> str:
    texts = [ax.get_title() for ax in fig.axes] + [t.get_text() for t in fig.texts]
    for ax in fig.axes:
        legend = ax.get_legend()
        if legend is not None:
            texts += [t.get_text() for t in legend.get_texts()]
    return " | ".join(texts)


def test_the_new_user_path_carries_the_design_name_everywhere(tmp_path, capsys):
    """Issue 25, items 1-2: design file from rmin, three values edited, then workspace,
    impact and view --replay: every file, JSON, title and legend says the design's own
    name, and the replay plays without --design."""
    from rmin_pin.statics.workspace import WorkspaceMap
    from rmin_pin.viz.plots_impact import plot_force_profile
    from rmin_pin.viz.plots_workspace import plot_workspaces

    design = tmp_path / "my.toml"
    assert main(["design", "--robot", "rmin", "--out", str(design)]) == 0
    _edit(design, stiffness="150.0", motor_torque_limit="20.0", free_length="0.09")
    name = read_design(design).name
    assert name.startswith("rmin-") and name != "rmin"
    capsys.readouterr()
    ws = tmp_path / "ws"
    assert main(["workspace", "--design", str(design), "--resolution", "0.03",
                 "--no-progress", "--processes", "1", "--out", str(ws)]) == 0  # fmt: skip
    files = sorted(p.name for p in ws.iterdir() if not p.name.startswith("."))
    assert files and all(name in f for f in files), files
    assert json.loads((ws / f"workspace_{name}.json").read_text())["robot"] == name
    wmap = WorkspaceMap.load(ws / f"workspace_{name}.npz")  # nothing else needed
    assert wmap.design is not None and wmap.design.name == name
    titles = _titles(plot_workspaces([wmap]))
    assert name in titles and "R-Min" not in titles
    imp = tmp_path / "imp"
    assert main(["impact", "--design", str(design), "--out", str(imp)]) == 0
    summary = json.loads((imp / "impact.json").read_text())
    assert summary["robot"] == name and summary["design"]["name"] == name
    saved = rmin_pin.ImpactResult.load(imp / "impact.npz")
    assert saved.design is not None and saved.design.design_hash == summary["design_hash"]
    capsys.readouterr()
    page = tmp_path / "replay.html"
    assert main(["view", "--replay", str(imp / "impact.npz"), "--html", str(page)]) == 0
    err = capsys.readouterr().err
    assert err.startswith(f"{name}: impact replay")
    assert f"<title>rmin_pin: {name}</title>" in page.read_text()
    # the impact figure of the same scenario: titled with the design's name
    from rmin_pin.impact.scenario.run import ImpactScenario, simulate_impact

    res = simulate_impact(ImpactScenario(read_design(design), "Co", "head", 1.0))
    title = _titles(plot_force_profile(res))
    assert name in title and "RobotParameters" not in title and len(title) < 200


def test_a_result_given_to_another_design_is_refused_naming_both(tmp_path, capsys):
    design = tmp_path / "my.toml"
    write_design(with_overrides(RMIN, {"spring.stiffness": 150.0}), design)
    imp = tmp_path / "imp"
    assert main(["impact", "--design", str(design), "--out", str(imp)]) == 0
    capsys.readouterr()
    rc = main(["view", "--replay", str(imp / "impact.npz"), "--robot", "rmin",
               "--html", str(tmp_path / "x.html")])  # fmt: skip
    err = capsys.readouterr().err
    mine = read_design(design)
    assert rc == 2 and mine.name in err and "'rmin'" in err
    assert mine.design_hash[:8] in err and RMIN.design_hash[:8] in err
    assert len(err.strip().splitlines()) == 1
    with pytest.raises(DesignMismatchError):
        rmin_pin.Equilibrium.load(_saved_equilibrium(mine, tmp_path), rmin_pin.load("rmin"))


def test_a_set_run_replays_without_design(tmp_path, capsys):
    imp = tmp_path / "imp"
    assert main(["impact", "--robot", "fivebar", "--set", "motor_torque_limit=30",
                 "--config", "Sp", "--out", str(imp)]) == 0  # fmt: skip
    capsys.readouterr()
    assert main(["view", "--replay", str(imp / "impact.json"),
                 "--html", str(tmp_path / "r.html")]) == 0  # fmt: skip
    assert capsys.readouterr().err.startswith("fivebar-")


def _saved_equilibrium(design, folder: Path) -> Path:
    eq = rmin_pin.inverse_geometrico_static(rmin_pin.load(design), (0.0, -0.48))
    eq.save(folder / "eq")
    return folder / "eq"


# ------------------------------------------------------------ item 10: design files
def test_design_files_accept_every_set_key(tmp_path):
    path = tmp_path / "split.toml"
    text = design_toml(RMIN) + "\n[distal]\nsplit = 0.55\n"
    path.write_text(text)
    from_file = read_design(path)
    from_set = with_overrides(RMIN, {"distal.split": 0.55})
    assert from_file.design_hash == from_set.design_hash
    assert from_file.legs[0][1].length == 0.22 and from_file.name == from_set.name


def test_values_are_written_rounded_to_what_was_given(tmp_path, capsys):
    out = tmp_path / "s.toml"
    assert main(["design", "--robot", "rmin", "--set", "distal.split=0.55",
                 "--out", str(out)]) == 0  # fmt: skip
    text = out.read_text()
    assert "length = 0.22\n" in text and "0.22000000000000003" not in text
    assert "length = 0.18\n" in text
    assert not re.search(r"\d{15,}", text.split("[working_mode]")[0])  # no float noise


def test_a_changed_length_warns_or_rescales(tmp_path, capsys):
    with pytest.warns(LengthChangeWarning, match="proximal.com"):
        kept = with_overrides(RMIN, {"proximal.length": 0.3})
    assert kept.legs[0][0].com == RMIN.legs[0][0].com
    with warnings.catch_warnings():
        warnings.simplefilter("error")
        scaled = with_overrides(RMIN, {"proximal.length": 0.3}, rescale=True)
        set_too = with_overrides(RMIN, {"proximal.length": 0.3, "proximal.com": 0.02,
                                        "proximal.inertia": 0.04})  # fmt: skip
    link = scaled.legs[0][0]
    assert link.com == pytest.approx(0.0148 * 0.3 / 0.28, rel=1e-11)
    assert link.inertia == pytest.approx(0.0348 * (0.3 / 0.28) ** 2, rel=1e-11)
    assert set_too.legs[0][0].com == 0.02
    # a length edited in a file (com and inertia still the built-in's) warns too
    path = write_design(RMIN, tmp_path / "l.toml")
    _edit(path, length="0.3")
    with pytest.warns(LengthChangeWarning, match="proximal.length"):
        read_design(path)
    assert main(["design", "--robot", "rmin", "--set", "proximal.length=0.3", "--rescale",
                 "--out", str(tmp_path / "r.toml")]) == 0  # fmt: skip
    assert read_design(tmp_path / "r.toml").legs[0][0] == link


def test_a_misspelt_nested_key_lists_the_valid_ones(tmp_path):
    path = tmp_path / "typo.toml"
    path.write_text(design_toml(RMIN).replace("free_length =", "free_lenght =", 1))
    with pytest.raises(ParameterError) as err:
        read_design(path)
    message = str(err.value)
    assert "spring.free_lenght" in message and "did you mean free_length" in message
    assert "stiffness" in message and "count" in message
    path.write_text(design_toml(RMIN).replace("com =", "centre =", 1))
    with pytest.raises(ParameterError, match=r"proximal\.centre.*inertia.*com"):
        read_design(path)


def test_a_shared_link_table_beside_per_leg_tables_is_refused(tmp_path):
    split = with_overrides(RMIN, {"leg1.proximal.mass": 7.0})
    text = design_toml(split)
    assert "[leg1.proximal]" in text
    path = tmp_path / "legs.toml"
    path.write_text(text + "\n[proximal]\nlength = 0.28\nmass = 60.0\ninertia = 0.0348\n"
                    "com = 0.0148\nradius = 0.015\n")  # fmt: skip
    with pytest.raises(ParameterError, match=r"proximal.*leg1\.proximal"):
        read_design(path)


def test_design_validate_prints_the_checks(tmp_path, capsys):
    path = write_design(RMIN, tmp_path / "v.toml")
    _edit(path, stiffness="150.0", length="0.3")
    capsys.readouterr()
    assert main(["design", "--validate", str(path)]) == 0
    lines = capsys.readouterr().out.splitlines()
    assert len(lines) >= 6 and all(re.match(r"^(ok|warn|FAIL)\s", line) for line in lines)
    text = "\n".join(lines)
    assert "stable" in text and "proximal.length" in text and "rmin-" in text
    bad = tmp_path / "bad.toml"
    bad.write_text(design_toml(RMIN).replace("stiffness = 111.2", "stiffness = -1.0"))
    assert main(["design", "--validate", str(bad)]) == 2
    assert "spring.stiffness" in capsys.readouterr().err


# --------------------------------------------------------- item 12: reading results
def test_results_read_compactly(rmin, fivebar, tmp_path):
    from rmin_pin.control.tracking import track
    from rmin_pin.control.trajectory import motor_reference, reference_move
    from rmin_pin.dynamics.simulate import simulate
    from rmin_pin.dynamics.states import free_equilibrium
    from rmin_pin.safety.stiffness import contact_stiffness
    from rmin_pin.statics.workspace import compute_workspace

    eq = rmin_pin.inverse_geometrico_static(rmin, (0.0, -0.48))
    tr = simulate(rmin, free_equilibrium(rmin) + 0.02, np.zeros(4), 0.02, dt=1e-3)
    ref = motor_reference(fivebar, reference_move(), dt=2e-3)
    results = [
        eq, contact_stiffness(rmin, eq, "P"), tr, ref,
        track(fivebar, ref, t_before=0.0, t_after=0.0),
        compute_workspace(fivebar, resolution=0.05, processes=1, progress=False),
    ]  # fmt: skip
    for res in results:
        text = repr(res)
        assert len(text) < 300 and "array(" not in text and "\n" not in text, text
    assert not hasattr(eq, "as_dict") and eq.to_dict()["design_hash"] == eq.design_hash
    columns = list(tr.to_frame().columns)
    assert {"qg.q11", "qg.q12", "q.rho", "p.x", "tau.q21", "qc.q13"} <= set(columns)
    assert not any(re.search(r"_\d+$", c) for c in columns)
    loaded = rmin_pin.ImpactResult.load  # pairs with ImpactResult.save
    assert loaded.__self__ is rmin_pin.ImpactResult


# ------------------------------------------- issue 26, finding 9: a name is no path
@pytest.mark.parametrize("name", ["../../PWNED", "/tmp/rmin-pin-PWNED", "a/../../b"])
def test_a_design_name_never_writes_outside_out(tmp_path, name, capsys):
    design = tmp_path / "n.toml"
    write_design(dataclasses.replace(RMIN, name=name, motor_torque_limit=20.0), design)
    out = tmp_path / "u" / "sub"
    before = set(tmp_path.rglob("*")) | set(Path("/tmp").glob("rmin-pin-PWNED*"))
    for command in (["urdf"], ["export", "--format", "mjcf"], ["export", "--format", "epr"]):
        assert main([*command, "--design", str(design), "--out", str(out)]) == 0, command
    written = (set(tmp_path.rglob("*")) | set(Path("/tmp").glob("rmin-pin-PWNED*"))) - before
    assert written
    for p in written:
        assert p.resolve().is_relative_to(out.resolve()) or p in out.parents, p
    stem = file_stem(read_design(design))
    assert "/" not in stem and ".." not in stem and (out / f"{stem}.urdf").is_file()
    capsys.readouterr()
    assert main(["urdf", "--robot", "rmin", "--stem", "../x", "--out", str(out)]) == 2
    assert "not a plain file name" in capsys.readouterr().err
    assert not (out.parent / "x.urdf").exists()


def test_file_stems_are_sanitised_and_carry_the_hash():
    d = dataclasses.replace(RMIN, name="../../PWNED")
    assert file_stem(d) == f"PWNED-{d.design_hash[:8]}"
    assert file_stem(RMIN) == "rmin"
    derived = with_overrides(RMIN, {"spring.stiffness": 200.0})
    assert file_stem(derived) == derived.name
    assert file_stem(dataclasses.replace(RMIN, name="mine")) == f"mine-{RMIN.design_hash[:8]}"
    with pytest.raises(ParameterError, match="printable"):
        dataclasses.replace(RMIN, name="a\nb")


# ---------------------------------------- issue 26, finding 10: names escaped in HTML
def test_a_design_name_is_escaped_in_the_viewer_page(tmp_path, capsys):
    evil = '</title><script>alert("PWNED")</script><title>'
    design = tmp_path / "evil.toml"
    write_design(dataclasses.replace(RMIN, name=evil), design)
    page = tmp_path / "v.html"
    assert main(["view", "--design", str(design), "--html", str(page)]) == 0
    html = page.read_text()
    assert evil not in html and "<script>alert" not in html
    assert "&lt;/title&gt;&lt;script&gt;" in html
    assert html.count("<title>") == 1 and html.count("</title>") == 1
    head = html.split("<body>")[0]
    assert "<script>" not in head
    assert design_keys(read_design(design))["name"] == evil  # the label itself is kept


def test_a_design_file_of_any_extension_is_read_and_bounded(tmp_path):
    from rmin_pin.errors import ModelError

    path = tmp_path / "base.txt"
    path.write_text(design_toml(RMIN))
    assert rmin_pin.design_of(str(path)).design_hash == RMIN.design_hash
    with pytest.raises(ModelError, match="no design file 'nope.txt'"):
        rmin_pin.design_of("nope.txt")
    if Path("/dev/zero").exists():
        with pytest.raises(ModelError, match="not a regular file|larger than"):
            rmin_pin.design_of("/dev/zero")


def test_the_pinned_builtin_hashes_are_the_builtins():
    """naming pins the built-ins' hashes (so that it needs no design): they must be the
    hashes of Tables 1 and 2 as built, and name exactly the built-in robots."""
    from rmin_pin.robots.builtins import ROBOT_NAMES, builtin_design_hash, robot_parameters
    from rmin_pin.robots.naming import BUILTIN_HASHES

    assert tuple(BUILTIN_HASHES) == ROBOT_NAMES
    for name, pinned in BUILTIN_HASHES.items():
        assert builtin_design_hash(name) == pinned
        assert robot_parameters(name).name == name  # the built-in keeps its name
