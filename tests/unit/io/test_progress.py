"""The progress switch (trussnb.io.progress): a bar is drawn only when the caller asks for
one and ``TRUSSNB_PROGRESS`` is not ``0``."""
import io

import pytest

from trussnb.io.progress import bar, bars_enabled


@pytest.mark.parametrize("env, asked, shown", [
    (None, True, True), (None, False, False),      # unset: the caller decides
    ("1", True, True), ("1", False, False),
    ("0", True, False), ("0", False, False),       # 0 switches every bar off
    ("yes", True, True),                           # only "0" switches off
])
def test_the_switch_honours_the_caller_and_the_environment(monkeypatch, env, asked, shown):
    if env is None:
        monkeypatch.delenv("TRUSSNB_PROGRESS", raising=False)
    else:
        monkeypatch.setenv("TRUSSNB_PROGRESS", env)
    assert bars_enabled(asked) is shown


def _draw(**kw):
    out = io.StringIO()
    with bar(total=3, desc="frames", unit="frame", file=out, **kw) as b:
        disabled = b.disable            # (tqdm sets it on closing)
        for _ in range(3):
            b.update(1)
        n = b.n
    return disabled, n, out.getvalue()


def test_an_enabled_bar_counts_to_its_total_with_its_label(monkeypatch):
    monkeypatch.setenv("TRUSSNB_PROGRESS", "1")
    disabled, n, text = _draw()
    assert not disabled and n == 3
    assert "frames" in text and "3/3" in text and "frame" in text


@pytest.mark.parametrize("env, asked", [("0", True), ("1", False)])
def test_a_switched_off_bar_writes_nothing(monkeypatch, env, asked):
    monkeypatch.setenv("TRUSSNB_PROGRESS", env)
    disabled, _, text = _draw(progress=asked)
    assert disabled and text == ""
