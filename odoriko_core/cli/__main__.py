"""`python -m odoriko_core.cli` is the `odoriko` command."""

from odoriko_core.cli import main

raise SystemExit(main())
