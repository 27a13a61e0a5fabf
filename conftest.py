"""Project-wide pytest set-up (tests/ and the notebooks under nbval)."""
import os
import shutil
import tempfile

_made = None


def pytest_configure(config):
    """Unless TRUSSNB_OUTPUTS is set, write everything (the notebooks under
    nbval included: their kernels inherit it) to a fresh temporary folder, so
    a test run neither reads nor overwrites the results in outputs/."""
    global _made
    if "TRUSSNB_OUTPUTS" not in os.environ:
        _made = tempfile.mkdtemp(prefix="trussnb-pytest-")
        os.environ["TRUSSNB_OUTPUTS"] = _made


def pytest_unconfigure(config):
    if _made is not None:
        shutil.rmtree(_made, ignore_errors=True)
        os.environ.pop("TRUSSNB_OUTPUTS", None)
