"""``python -m cablers``: the ``cablers`` command (see :mod:`cablers.cli`)."""

from cablers.cli import main

raise SystemExit(main())
