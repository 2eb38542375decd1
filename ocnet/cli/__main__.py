"""``python -m ocnet.cli``."""

from ocnet.cli import main

raise SystemExit(main())
