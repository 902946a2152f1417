"""`python -m assemblyrl.cli`: the `assemblyrl` command."""

from assemblyrl.cli import main

raise SystemExit(main())
