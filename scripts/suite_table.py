#!/usr/bin/env python3
"""The suite's PPO table from the committed cells of docs/results/suite/.

For each robot and seed: the deterministic evaluation of the exported blob (20 episodes, reset
seeds 1000..1019, `eval_seedS.json`) and the training's own episodic return at the end (the mean
of the last 10 updates' `episodic_return` in `metrics_seedS.jsonl`: stochastic actions, the
statistic CleanRL's benchmark reports). Beside them CleanRL's published 1M-step results of
`ppo_continuous_action.py` (docs.cleanrl.dev, "ppo_continuous_action.py", the table against
openai/baselines' PPO: MuJoCo v2 envs under mujoco-py; CleanRL publishes no Ant number there).

    python3 scripts/suite_table.py [RESULTS_DIR]
"""
import json
import os
import statistics
import sys

CLEANRL = {  # robot: (env it was measured on, mean, std over seeds)
    "hopper": ("Hopper-v2", 2231.12, 656.72),
    "walker2d": ("Walker2d-v2", 3050.09, 1136.21),
    "halfcheetah": ("HalfCheetah-v2", 1822.82, 928.11),
    "ant": None,
}


def main():
    root = sys.argv[1] if len(sys.argv) > 1 else "docs/results/suite"
    print("| robot | seed | eval (blob, deterministic, 20 episodes) | training's last 10 updates (stochastic) | CleanRL ppo_continuous_action, 1M steps |")
    print("|---|---|---|---|---|")
    # Ant again without its 78 contact forces in the observation (Ant-v4's default, CleanRL's era;
    # --env-arg include_cfrc_ext_in_observation=false, label ppo-no-cfrc).
    for robot, label, name in [("hopper", "ppo", "hopper"), ("walker2d", "ppo", "walker2d"), ("halfcheetah", "ppo", "halfcheetah"),
                               ("ant", "ppo", "ant"), ("ant", "ppo-no-cfrc", "ant, no contact forces observed")]:
        d = os.path.join(root, robot, label)
        seeds = sorted(
            int(f[len("eval_seed"):-len(".json")]) for f in (os.listdir(d) if os.path.isdir(d) else []) if f.startswith("eval_seed")
        )
        ref = CLEANRL[robot]
        ref_text = f"{ref[1]:.0f} +- {ref[2]:.0f} ({ref[0]})" if ref else "not published"
        evals, trains = [], []
        for s in seeds:
            e = json.load(open(os.path.join(d, f"eval_seed{s}.json")))["objectives"]["return"]["mean"]
            lines = [json.loads(l) for l in open(os.path.join(d, f"metrics_seed{s}.jsonl"))]
            last = [l["episodic_return"] for l in lines[-10:] if l.get("episodic_return") is not None]
            t = sum(last) / len(last)
            evals.append(e)
            trains.append(t)
            print(f"| {name} | {s} | {e:.1f} | {t:.1f} | {ref_text} |")
        if len(seeds) > 1:
            sd = lambda xs: statistics.pstdev(xs)
            print(f"| {name} | mean of {len(seeds)} | {statistics.mean(evals):.1f} +- {sd(evals):.1f} | "
                  f"{statistics.mean(trains):.1f} +- {sd(trains):.1f} | {ref_text} |")
        if not seeds:
            print(f"| {name} | (none yet) | | | {ref_text} |")


if __name__ == "__main__":
    main()
