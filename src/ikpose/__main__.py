"""``python -m ikpose`` is the same as the ``ikpose`` command."""

from ikpose.cli import main

raise SystemExit(main())
