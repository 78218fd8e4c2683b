"""All benchmarks: the linear model's fast path and the truth simulator.

Prints throughput and ratios; compare ratios within one run (the machine is
noisy).  ``python scripts/bench.py [linear|moving|truth|marine|startup|memory|sweep]``.
"""
import os
import sys

sys.path.insert(0, os.path.dirname(os.path.abspath(__file__)))


def main(argv=None):
    which = (argv if argv is not None else sys.argv[1:]) or ["linear", "moving", "truth", "marine", "startup",
                                                              "memory", "sweep"]
    if "linear" in which:
        import bench_linear
        bench_linear.main([])
    if "moving" in which:
        import bench_moving
        bench_moving.main(["--memory"])
    if "truth" in which:
        import bench_truth
        bench_truth.main([])
    if "marine" in which:
        import bench_marine
        bench_marine.main([])
    if "startup" in which:
        import bench_startup
        bench_startup.main([])
    if "memory" in which:
        import bench_memory
        bench_memory.main([])
    if "sweep" in which:
        import bench_sweep
        bench_sweep.main([])
    return 0


if __name__ == "__main__":
    sys.exit(main())
