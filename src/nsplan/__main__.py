"""Run the command line: ``python -m nsplan``."""

from nsplan.cli import main

raise SystemExit(main())
