"""Command line: ``python -m trussnb COMMAND``."""
from trussnb.run.cli import main

raise SystemExit(main())
