"""Command line: ``python -m trussnb COMMAND``."""
from .cli import main

raise SystemExit(main())
