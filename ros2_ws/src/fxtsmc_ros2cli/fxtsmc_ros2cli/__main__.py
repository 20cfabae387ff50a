import sys

from fxtsmc_ros2cli.main import main

sys.exit(main())
