#!/usr/bin/python3
"""Sums a libtorch autograd-profiler Chrome trace per op: self time (the op's
duration less the ops it called), calls, and inclusive time, per profiled step.

    build/release/bench/model_bench --threads=1 --profile-train-step=/tmp/trace.json
    /usr/bin/python3 bench/profile_ops.py /tmp/trace.json [--steps 5] [--top 30]
"""
import argparse
import collections
import json


def main():
    parser = argparse.ArgumentParser(description=__doc__, formatter_class=argparse.RawDescriptionHelpFormatter)
    parser.add_argument("trace")
    parser.add_argument("--steps", type=int, default=5, help="steps the trace holds (model_bench profiles 5)")
    parser.add_argument("--top", type=int, default=30)
    args = parser.parse_args()
    with open(args.trace) as f:
        events = [e for e in json.load(f) if e.get("ph") == "X"]
    by_thread = collections.defaultdict(list)
    for e in events:
        by_thread[e.get("tid")].append(e)
    self_us = collections.Counter()
    total_us = collections.Counter()
    calls = collections.Counter()
    wall_us = 0.0
    for thread_events in by_thread.values():
        # Parents first: earlier start, and the longer one at equal starts.
        thread_events.sort(key=lambda e: (e["ts"], -e["dur"]))
        stack = []  # [end, name, child time]
        def close(until):
            while stack and stack[-1][0] <= until:
                end, name, children, dur = stack.pop()
                self_us[name] += dur - children
        for e in thread_events:
            close(e["ts"])
            if stack:
                stack[-1][2] += e["dur"]
            else:
                wall_us += e["dur"]
            stack.append([e["ts"] + e["dur"], e["name"], 0.0, e["dur"]])
            total_us[e["name"]] += e["dur"]
            calls[e["name"]] += 1
        close(float("inf"))
    per_step = 1000.0 * args.steps
    print(f"{sum(self_us.values()) / per_step:.1f} ms of ops per step (top-level {wall_us / per_step:.1f} ms), "
          f"{sum(calls.values()) / args.steps:.0f} op calls per step")
    print(f"{'op':48s} {'self ms':>8s} {'share':>6s} {'calls':>6s} {'incl ms':>8s}")
    everything = sum(self_us.values())
    for name, us in self_us.most_common(args.top):
        print(f"{name[:48]:48s} {us / per_step:8.2f} {100 * us / everything:5.1f}% {calls[name] / args.steps:6.0f} "
              f"{total_us[name] / per_step:8.2f}")


if __name__ == "__main__":
    main()
