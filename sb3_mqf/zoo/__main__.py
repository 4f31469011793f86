"""``python -m sb3_mqf.zoo train ...``: the ``sb3-mqf`` command without its console script."""

import sys

from sb3_mqf.zoo.cli import main

sys.exit(main())
