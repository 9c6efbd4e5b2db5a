"""`python -m lander`: the same as the `lander` command."""

import sys

from lander.cli import main

sys.exit(main())
