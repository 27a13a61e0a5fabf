import matplotlib
import pytest

matplotlib.use("Agg")


@pytest.fixture
def tmp_outputs(tmp_path, monkeypatch):
    """Point TRUSSNB_OUTPUTS at a temporary folder."""
    monkeypatch.setenv("TRUSSNB_OUTPUTS", str(tmp_path / "outputs"))
    return tmp_path / "outputs"
