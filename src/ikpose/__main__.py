"""``python -m ikpose`` is the same as the ``ikpose`` command."""

from ikpose.cli.main import main

raise SystemExit(main())
