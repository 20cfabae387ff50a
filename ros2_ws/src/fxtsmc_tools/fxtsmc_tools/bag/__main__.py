import sys

from fxtsmc_tools.bag.main import main

sys.exit(main())
