import sys

from fxtsmc_tools.ros2cli.main import main

sys.exit(main())
