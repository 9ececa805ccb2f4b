"""Runtime breakdown per inference call (the paper's Appendix B.3 table); see lerobot_embodisteer/eval/bench.py.

python scripts/bench_steering.py --policy.device=cuda --preset=paper --threads=1
"""

import draccus

from lerobot_embodisteer.cli_configs import BenchCmd
from lerobot_embodisteer.eval.bench import main

if __name__ == "__main__":
    main(draccus.parse(BenchCmd))
