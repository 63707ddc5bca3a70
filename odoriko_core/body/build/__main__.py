"""`python -m odoriko_core.body.build [--out DIR]`: the builder's own command line (docs/body.md)."""

from odoriko_core.body.build import main

raise SystemExit(main())
