"""The ``modes`` command prints the case's frequencies and vertical flags."""
import re

from trussnb.run.cli import main
from trussnb.synth.world import case_model
from trussnb.io.params import load_params


def test_modes_command_prints_case_frequencies(capsys):
    assert main(["modes", "--case", "damage01", "--n", "8"]) == 0
    out = capsys.readouterr().out
    rows = re.findall(r"^\s+(\d+)\s+([\d.]+)\s+(yes \(V\d\)|no)$", out, re.M)
    assert len(rows) == 8
    expect = case_model(load_params("damage01", "full")).modes(8)
    for (m, f, tag), fe, order in zip(rows, expect.frequency.values,
                                      expect.vertical_order.values):
        assert abs(float(f) - fe) < 1e-3
        assert (tag != "no") == bool(order)
    assert "member 3" in out
