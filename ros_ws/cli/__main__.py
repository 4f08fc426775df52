import sys

from ros_ws.cli import main

sys.exit(main())
