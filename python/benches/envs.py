"""Agent-steps per second of ARSOn's environments against DSSE's, side by side in one run.

    python python/benches/envs.py [--seconds S]
    python python/benches/envs.py --vector-steps N


Needs the `arson` package (pip install ./python: a release build) and `dsse` (pip install
dsse). Every environment is stepped with random actions drawn up front; an agent-step is one
UAV's action taken (DSSE's parallel step of 4 drones is 4). Each figure is the best of three
rounds of S seconds (default 3), the environments taking turns. With --vector-steps, it only
steps VectorSearchEnv(1024) N times and exits: a fixed amount of work, to time two builds as
whole processes in turn (/usr/bin/time -v of each).
"""

import argparse
import platform
import time

import numpy as np


def dsse_steps(seconds):
    from DSSE import DroneSwarmSearch

    env = DroneSwarmSearch(grid_size=20, drone_amount=4, render_mode="ansi")
    rng = np.random.default_rng(0)
    env.reset(seed=0)
    steps, t0 = 0, time.perf_counter()
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            actions = {a: int(rng.integers(env.action_space(a).n)) for a in env.agents}
            _, _, terminations, truncations, _ = env.step(actions)
            steps += len(actions)
            if any(terminations.values()) or any(truncations.values()) or not env.agents:
                env.reset()
    return steps / (time.perf_counter() - t0)


def aec_steps(seconds):
    import arson.env

    env = arson.env.aec_env(agents=4, grid="20x20")
    env.reset(seed=0)
    actions = np.random.default_rng(0).integers(400, size=1 << 16).tolist()
    steps, t0, k = 0, time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        for _ in range(100):
            _, _, terminated, truncated, _ = env.last()
            if terminated or truncated:
                env.reset()
                continue
            env.step(actions[k])
            k = (k + 1) & 0xFFFF
            steps += 1
    return steps / (time.perf_counter() - t0)


def vector_steps(seconds, n=1024):
    import arson.env

    env = arson.env.VectorSearchEnv(num_envs=n, grid="20x20")
    env.reset(seed=0)
    batches = np.random.default_rng(0).integers(400, size=(64, n))
    steps, t0, k = 0, time.perf_counter(), 0
    while time.perf_counter() - t0 < seconds:
        env.step(batches[k])
        k = (k + 1) % 64
        steps += n
    return steps / (time.perf_counter() - t0)


def main():
    parser = argparse.ArgumentParser(description=__doc__.splitlines()[0])
    parser.add_argument("--seconds", type=float, default=3.0)
    parser.add_argument("--vector-steps", type=int, default=None)
    args = parser.parse_args()
    if args.vector_steps is not None:
        import arson.env

        env = arson.env.VectorSearchEnv(num_envs=1024, grid="20x20")
        env.reset(seed=0)
        batches = np.random.default_rng(0).integers(400, size=(64, 1024))
        for k in range(args.vector_steps):
            env.step(batches[k % 64])
        return
    import arson

    benches = {"dsse DroneSwarmSearch(20, 4 drones)": dsse_steps,
               "arson aec_env(agents=4, 20x20)": aec_steps,
               "arson VectorSearchEnv(1024, 20x20)": vector_steps}
    best = {name: 0.0 for name in benches}
    for _ in range(3):
        for name, bench in benches.items():
            best[name] = max(best[name], bench(args.seconds))
    print(f"# {arson.version}; {platform.processor() or platform.machine()}, "
          f"{time.strftime('%Y-%m-%d')}")
    base = best["dsse DroneSwarmSearch(20, 4 drones)"]
    for name, rate in best.items():
        print(f"{name:40s} {rate:12.0f} agent-steps/s  {rate / base:7.1f}x DSSE")


if __name__ == "__main__":
    main()
