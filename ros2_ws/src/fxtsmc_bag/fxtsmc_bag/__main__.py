import sys

from fxtsmc_arithmetic.pinning import pin_this_process
from fxtsmc_bag.main import main

pin_this_process()  # as every entry point (fxtsmc_arithmetic.pinning)
sys.exit(main())
