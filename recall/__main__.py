"""`python -m recall` is the `recall` command."""
import sys

from recall.repl.cli import main

sys.exit(main())
