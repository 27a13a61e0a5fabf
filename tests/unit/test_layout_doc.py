"""docs/layout.md keeps up with the package: its tree names every module, and no other."""
import importlib.util
import sys
from pathlib import Path

ROOT = Path(__file__).resolve().parents[2]


def _tool():
    spec = importlib.util.spec_from_file_location("_layout_tool", ROOT / "tools" / "layout.py")
    mod = importlib.util.module_from_spec(spec)
    sys.modules[spec.name] = mod          # its dataclass looks its module up
    spec.loader.exec_module(mod)
    return mod


layout = _tool()


def test_the_tree_parser_reads_folders_several_names_and_continuations():
    text = """
```
trussnb/
  __init__.py      the calls, load_params,
                   track_video.py-like continuation, STAGES
  io/              bottom
    video.py         video
  synth/           world
    render.py, _render_kernels.py   the renderer
    site/            effects
      _lens.py         lens
  plots.py         figures
notebooks/         not the package
  x.py             nor this
```
"""
    assert layout.tree_entries(text) == ["", "", "io/", "io/video.py", "synth/",
                                         "synth/render.py", "synth/_render_kernels.py",
                                         "synth/site/", "synth/site/_lens.py", "plots.py"]


def test_every_module_has_a_summary_and_a_size():
    mods = layout.modules()
    assert len(mods) > 100
    names = {m.name for m in mods}
    assert {"", "io/", "io/video.py", "method/modal_id/", "method/modal_id/_efdd.py"} <= names
    assert all(m.lines > 0 for m in mods)
    assert [m.name for m in mods if not m.summary] == []
    assert layout.tree().splitlines()[0].startswith("trussnb/")


def test_docs_layout_names_every_module_and_no_other():
    missing, stale = layout.check((ROOT / "docs" / "layout.md").read_text(encoding="utf-8"))
    assert not missing, ("docs/layout.md's tree lacks these modules of trussnb/ "
                         "(tools/layout.py --tree prints a line to start from): "
                         + ", ".join(missing))
    assert not stale, "docs/layout.md's tree names modules that do not exist: " + ", ".join(stale)


def test_a_new_module_is_noticed(tmp_path):
    pkg = tmp_path / "trussnb"
    (pkg / "io").mkdir(parents=True)
    (pkg / "__init__.py").write_text('"""Top."""\n')
    (pkg / "io" / "__init__.py").write_text('"""IO."""\n')
    (pkg / "io" / "new.py").write_text('"""New."""\n')
    text = "```\ntrussnb/\n  io/  x\n    old.py  y\n```\n"
    assert layout.check(text, pkg) == (["io/new.py"], ["io/old.py"])
