#!/usr/bin/env python3
"""Samples a motion from the service's learned prior, decodes it at 60 fps and plots the heights of the wrists and
ankles over time and the pelvis's path seen from above, to a PNG.

    /usr/bin/python3 client/python/examples/decode_plot.py -o motion.png --seed 17 --duration-s 4
    MOTIONPRIOR_TARGET=prior.internal:50051 /usr/bin/python3 client/python/examples/decode_plot.py -o motion.png

Needs a running motionprior-server (deploy/run.sh) and Debian's python3-matplotlib.
"""

from __future__ import annotations

import argparse
import os
import sys
from pathlib import Path

import matplotlib

matplotlib.use("Agg")  # files only: no display needed
import matplotlib.pyplot as plt  # noqa: E402

sys.path.insert(0, str(Path(__file__).resolve().parents[1]))  # the motionprior package beside this folder
from motionprior import Client, DecodeOutputs  # noqa: E402

PLOTTED_JOINTS = ("left_wrist", "right_wrist", "left_ankle", "right_ankle")


def main() -> int:
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("-o", "--output", required=True, type=Path, help="PNG to write")
    parser.add_argument("--target", default=os.environ.get("MOTIONPRIOR_TARGET", "127.0.0.1:50051"),
                        help="server host:port (default $MOTIONPRIOR_TARGET or 127.0.0.1:50051)")
    parser.add_argument("--seed", type=int, default=17)
    parser.add_argument("--duration-s", type=float, default=4.0)
    parser.add_argument("--fps", type=float, default=60.0, help="decoding rate, frames per second")
    args = parser.parse_args()

    with Client(args.target) as client:
        info = client.model_info()
        sample = client.sample(count=1, duration_s=args.duration_s, seed=args.seed)
        # Any rate: the decoder is continuous in time, whatever rate the prior was trained at.
        decoded = client.decode(sample.latents[0], fps=args.fps, outputs=DecodeOutputs(joints=True))

    times = decoded.motion.timestamps_s
    joints = decoded.joints_m  # [T, 22, 3] metres, Y up
    figure, (heights, path) = plt.subplots(1, 2, figsize=(10, 4), gridspec_kw={"width_ratios": [2, 1]})
    for name in PLOTTED_JOINTS:
        heights.plot(times, joints[:, info.output_joint_names.index(name), 1], label=name.replace("_", " "))
    heights.set_xlabel("time (s)")
    heights.set_ylabel("height y (m)")
    heights.set_title(f"decoded at {args.fps:g} fps ({len(times)} frames)")
    heights.legend(loc="best", ncol=2, fontsize="small")
    heights.grid(alpha=0.3)

    pelvis = joints[:, info.output_joint_names.index("pelvis")]
    path.plot(pelvis[:, 0], pelvis[:, 2], color="0.3")
    path.scatter(pelvis[[0, -1], 0], pelvis[[0, -1], 2], c=["tab:green", "tab:red"], zorder=3)
    path.annotate("start", pelvis[0, [0, 2]], textcoords="offset points", xytext=(5, 5))
    path.annotate("end", pelvis[-1, [0, 2]], textcoords="offset points", xytext=(5, 5))
    path.set_aspect("equal", adjustable="datalim")
    path.set_xlabel("x (m)")
    path.set_ylabel("z (m)")
    path.set_title("pelvis from above")
    path.grid(alpha=0.3)

    prior = " ".join(filter(None, (sample.prior.name.lower(), "prior", sample.sequence_prior_version)))
    figure.suptitle(f"{info.model_version}: a {args.duration_s:g} s sample (seed {args.seed}, {prior})")
    figure.tight_layout()
    figure.savefig(args.output, dpi=100)
    print(f"{args.output}: {len(times)} frames of {info.model_version}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
