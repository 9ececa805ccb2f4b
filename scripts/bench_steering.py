"""Runtime breakdown per inference call (the paper's Appendix B.3 table); see lerobot_embodisteer/eval/bench.py."""

from lerobot_embodisteer.eval.bench import main

if __name__ == "__main__":
    main()
