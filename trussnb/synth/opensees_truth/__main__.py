"""A worker process of :func:`trussnb.synth.opensees_truth._run_parallel`.

``python -m trussnb.synth.opensees_truth JOB`` runs the pickled job ``JOB`` (one force
set's Newmark integration) and pickles its info beside it.
"""
import sys

from trussnb.synth.opensees_truth._newmark import _worker_main

if __name__ == "__main__":
    _worker_main(sys.argv[1])
