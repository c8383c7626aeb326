import sys

from asv_agent.cli.main import main

sys.exit(main())
