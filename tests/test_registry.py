"""pvtol.controllers.register: a user's controller by name in the library, the analyses and the
command line (``--plugin MODULE``, the entry-point group ``pvtol.controllers``)."""

from __future__ import annotations

import csv
import sys
import textwrap
from dataclasses import dataclass
from pathlib import Path

import numpy as np
import pytest

import pvtol
from pvtol import controllers as C
from pvtol.cli.main import main

HERE = Path(__file__).resolve().parent


@pytest.fixture
def clean_registry():
    """Whatever a test registers is gone afterwards (the built-ins as they were)."""
    before = dict(C.REGISTRY)
    yield
    C.REGISTRY.clear()
    C.REGISTRY.update(before)
    C._default.cache_clear()
    C._entry_points.cache_clear()
    sys.modules.pop("_mine_plugin", None)
    sys.modules.pop("pvtol_test_ep_controller", None)


@dataclass(frozen=True)
class Faster(C.PaperController):
    name = "faster"


def test_a_registered_class_is_a_name_everywhere(clean_registry):
    assert C.register("faster", Faster) is Faster
    assert "faster" in C.available() and isinstance(C.make("faster"), Faster)
    assert C.make("faster", gains={"x": (3.0, 2.0)}).gains.x == (3.0, 2.0)  # options go to the constructor
    by_name = pvtol.simulate(pvtol.PAPER_X0, 5.0, controller="faster", t_eval=[5.0])
    by_object = pvtol.simulate(pvtol.PAPER_X0, 5.0, controller=Faster(), t_eval=[5.0])
    np.testing.assert_array_equal(by_name.states, by_object.states)
    C.unregister("faster")
    with pytest.raises(pvtol.PvtolInputError, match="unknown controller 'faster'"):
        C.make("faster")


def test_register_as_a_decorator_and_a_factory(clean_registry):
    @C.register("decorated")
    class Decorated(C.PaperController):
        pass

    assert C.REGISTRY["decorated"] is Decorated
    C.register("factory", lambda **kw: C.PaperController(**kw))
    assert C.make("factory", target=(1.0, 2.0)).target == (1.0, 2.0)
    C.register("not-a-controller", lambda **kw: 42)
    with pytest.raises(pvtol.PvtolInputError, match="'not-a-controller': its factory returned 42, not a"):
        C.make("not-a-controller")


def test_a_built_in_name_is_refused_unless_replace(clean_registry):
    with pytest.raises(pvtol.PvtolInputError, match=r"'paper' is taken by a built-in controller.*replace=True"):
        C.register("paper", Faster)
    assert C.REGISTRY["paper"] is C.PaperController
    C.register("faster", Faster)
    with pytest.raises(pvtol.PvtolInputError, match="'faster' is taken by"):
        C.register("faster", Faster)
    C.register("paper", Faster, replace=True)
    assert isinstance(C.make("paper"), Faster)  # the cached default instance is dropped on replacement
    with pytest.raises(pvtol.PvtolInputError, match="built-in"):
        C.unregister("lqr")


class NotAController:
    pass


@dataclass(frozen=True)
class NoLaw(C.Controller):
    def params_array(self):
        return np.zeros(0)

    def to_dict(self):
        return {}


@dataclass(frozen=True)
class NoParams(C.Controller):
    law = C.PaperController.law


@pytest.mark.parametrize(
    "name, obj, match",
    [
        (
            "x",
            NotAController,
            "NotAController cannot be controller 'x': it does not subclass pvtol.controllers.Controller",
        ),
        ("x", NoLaw, "NoLaw cannot be controller 'x': it has no compiled law"),
        ("x", NoParams, "NoParams cannot be controller 'x': it does not define params_array()"),
        ("x", 3.0, "give a Controller subclass or a function returning a Controller"),
        ("x", C.PaperController(), "give a Controller subclass or a function"),
        ("two words", Faster, "name must be letters, digits"),
        ("a,b", Faster, "name must be letters, digits"),
        (7, Faster, "name must be letters, digits"),
    ],
    ids=["not a subclass", "no law", "no params_array", "not callable", "an instance", "space", "comma", "not str"],
)
def test_what_does_not_meet_the_interface_is_refused_clearly(clean_registry, name, obj, match):
    with pytest.raises(pvtol.PvtolInputError, match=match):
        C.register(name, obj)
    assert name not in C.REGISTRY


def _install_entry_point(root: Path, name: str, value: str) -> None:
    """A distribution on sys.path that names a controller in the group pvtol.controllers."""
    info = root / "pvtol_test_ep-0.1.dist-info"
    info.mkdir()
    (info / "METADATA").write_text("Metadata-Version: 2.1\nName: pvtol-test-ep\nVersion: 0.1\n", encoding="utf-8")
    (info / "entry_points.txt").write_text(f"[{C.ENTRY_POINT_GROUP}]\n{name} = {value}\n", encoding="utf-8")


def test_an_entry_point_is_listed_and_loaded_when_first_made(clean_registry, tmp_path, monkeypatch):
    (tmp_path / "pvtol_test_ep_controller.py").write_text(
        textwrap.dedent("""
        from dataclasses import dataclass
        from pvtol.controllers import PaperController

        @dataclass(frozen=True)
        class FromEntryPoint(PaperController):
            name = "from-ep"
    """),
        encoding="utf-8",
    )
    _install_entry_point(tmp_path, "from-ep", "pvtol_test_ep_controller:FromEntryPoint")
    monkeypatch.syspath_prepend(str(tmp_path))
    C._entry_points.cache_clear()
    assert "from-ep" in C.available() and "from-ep" not in C.REGISTRY  # listed, not yet imported
    assert "pvtol_test_ep_controller" not in sys.modules
    ctrl = C.make("from-ep")
    assert type(ctrl).__name__ == "FromEntryPoint" and "from-ep" in C.REGISTRY


def test_a_broken_entry_point_is_one_clear_error(clean_registry, tmp_path, monkeypatch):
    _install_entry_point(tmp_path, "broken", "no_such_module_anywhere:Law")
    monkeypatch.syspath_prepend(str(tmp_path))
    C._entry_points.cache_clear()
    with pytest.raises(pvtol.PvtolInputError, match=r"'broken': its entry point 'no_such_module_anywhere:Law'.*failed"):
        C.make("broken")


def test_the_command_line_finds_a_controller_a_plugin_registers(clean_registry, tmp_path, monkeypatch, capsys):
    monkeypatch.syspath_prepend(str(HERE))
    out = tmp_path / "cmp"
    code = main(
        [
            "--plugin",
            "_mine_plugin",
            "compare",
            "--controllers",
            "paper,mine",
            "--cases",
            "nominal",
            "--n-sample",
            "2",
            "--roa-resolution",
            "2",
            "--out",
            str(out),
            "--no-progress",
        ]
    )
    captured = capsys.readouterr()
    assert code == 0, captured.err
    with open(out / "compare.csv", newline="", encoding="utf-8") as fh:
        rows = {r["controller"]: r for r in csv.DictReader(fh)}
    assert set(rows) == {"paper", "mine"}
    # the registered law ran: its x loop is faster, so the example settles at another time than the paper's
    from _mine_plugin import Mine

    direct = pvtol.simulate(pvtol.PAPER_X0, 120.0, controller=Mine(), converge_tol=1e-3, t_eval=[120.0])
    assert float(rows["mine"]["example_settling"]) == pytest.approx(direct.settling_time, rel=1e-12)
    assert float(rows["mine"]["example_settling"]) != float(rows["paper"]["example_settling"])
    assert "mine" in (out / "report.md").read_text(encoding="utf-8")


def test_a_plugin_is_imported_before_the_commands_options_are_read(clean_registry, tmp_path, monkeypatch, capsys):
    """margin's --controller checks the name while the options are parsed: the plugin came first."""
    monkeypatch.syspath_prepend(str(HERE))
    out = tmp_path / "margin"
    assert main(["--plugin", "_mine_plugin", "margin", "--controller", "mine", "--out", str(out)]) == 0, (
        capsys.readouterr().err
    )
    assert capsys.readouterr().out.startswith("mine: J(eps) Hurwitz for eps in")
    assert "controller mine (designed on its nominal model" in (out / "report.md").read_text(encoding="utf-8")


@pytest.mark.parametrize(
    "argv, match",
    [
        (["--plugin", "no_such_plugin_module", "compare"], "cannot import no_such_plugin_module"),
        (["--plugin", "not a module", "compare"], "is not a module name"),
        (["compare", "--controllers", "mine", "--out", "{out}"], "unknown controller 'mine'"),
    ],
)
def test_a_missing_plugin_or_controller_is_one_line_and_exit_2(clean_registry, tmp_path, capsys, argv, match):
    code = main([a.replace("{out}", str(tmp_path / "o")) for a in argv])
    err = capsys.readouterr().err
    assert code == 2 and len(err.strip().splitlines()) == 1
    assert match in err
