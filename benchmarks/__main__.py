"""python -m benchmarks: every cost figure of `make bench`."""

import sys

from benchmarks.run import main

sys.exit(main())
