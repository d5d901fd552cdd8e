"""python -m srm_cosim.cli: the srm-cosim command."""

import sys

from srm_cosim.cli.app import main

sys.exit(main())
