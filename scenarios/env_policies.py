"""A random policy and the paper's policy on ``tow_circle``, through the dm_env environment.

    python scenarios/env_policies.py [--duration S] [--seed N]

Each policy runs one episode of ``atcr_mj.env.make("tow_circle")`` (realistic sensing,
3 trolleys, the scenario's 40 s unless ``--duration``); the script prints its return, how
the episode ended and its funnel figures from the harness trace of the episode: the share of
control ticks with the true position error inside the funnel on x and y, and the largest
``|e_i| / (eps_i rho_i)``. The paper's policy (PPC+ASMDOB) is what ``atcr-mj run
tow_circle`` runs, bit for bit; a learned controller plugs in the same way (any callable
``timestep -> action``).
"""

from __future__ import annotations

import argparse
import sys
import time

from atcr_mj import env as atcr_env
from atcr_mj.env.reward import funnel_stats
from atcr_mj.errors import ConfigError


def main(argv: list[str] | None = None) -> int:
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("--duration", type=float, help="episode length (s); default: the "
                    "scenario's")
    ap.add_argument("--seed", type=int, default=0, help="seed of the random policy")
    args = ap.parse_args(argv)
    sets = {} if args.duration is None else {"duration": args.duration}
    try:
        env = atcr_env.make("tow_circle", record=True, **sets)
    except ConfigError as exc:
        print(f"env_policies: error: {exc}", file=sys.stderr)
        return 2
    cfg = env.task.config
    print(f"{cfg.name}: {cfg.duration:g} s, {cfg.trolleys} trolleys, floor mu {cfg.floor.mu}, "
          f"sensing {cfg.sensing.mode}; action {env.action_spec().name}")
    print(f"{'policy':<12} {'return':>10} {'steps':>6} {'end':<24} {'inside funnel':>13} "
          f"{'max |e|/(eps rho)':>17} {'wall s':>7}")
    for policy in (atcr_env.RandomPolicy(env, seed=args.seed), atcr_env.PaperPolicy(env)):
        t0 = time.perf_counter()
        ep = atcr_env.rollout(env, policy)
        wall = time.perf_counter() - t0
        stats = funnel_stats(env.task.trace())
        end = f"fault: {ep.fault}" if ep.fault else "duration"
        print(f"{policy.name:<12} {ep.ret:>10.2f} {ep.steps:>6} {end:<24.24} "
              f"{stats['inside_share']:>12.1%} {stats['max_ratio']:>17.3f} {wall:>7.1f}")
    return 0


if __name__ == "__main__":
    sys.exit(main())
