"""Closed-loop stability of the thesis controller, ``ReferencePolicy(stabilize=True)``, the
equilibrium-aware Jacobian (``jacobian="equilibrium"``), ``stable-hydro-no-thrusters``,
``stable-hydro-damped`` and ``stable-hydro-quasi-static``.

Run: ``python benchmarks/stability.py [--random 20] [--out docs/stability]`` (a few minutes;
``> docs/stability/stability.md`` keeps the output). The default water (added mass included).
Linearises physics plus controller (36 states, :mod:`baselines.stability`) at the closed
loop's fixed point next to hold configurations with restoring forces: q0 (eq. 4.3), the end
configurations of the thesis maneuver at half and full size (run with position feedback in the
model without restoring forces, Cases 3), and ``--random`` random configurations (seeded).
Prints, per configuration and controller, the largest growth rate, its period and its dominant
states; per controller the largest and median rate and how many configurations have a mode
above +0.02/s; for ``stable-hydro-damped`` the holds whose quasi-static loop gain J_eq J# has
an eigenvalue with a negative real part (:func:`baselines.stability.quasi_static_loop_gains`)
against those that grow; then the largest growth rate against the CLIK gain K; writes
``eigenvalues.png`` and ``gain.png``; then both
controllers on ``--episodes`` random reachable trajectories.
"""

from __future__ import annotations

import argparse
import itertools
from pathlib import Path

import numpy as np

from baselines import ReferencePolicy, evaluate, rollout
from baselines.policies import DAMPED_ARM, HYDRO_CLIK_GAIN, QUASI_STATIC_WEIGHT
from baselines.stability import (
    NEUTRAL_TOLERANCE,
    hold_env,
    linearize,
    modes,
    quasi_static_loop_gains,
)
from usm_gym import mjcf, trajectories
from usm_gym.envs import TrackEnv

VARIANTS = {
    "thesis (CLIK K = 3)": {},
    "thesis + attitude damping": {"attitude_damping": True},
    "stabilize=True": {"stabilize": True},
    "hydrodynamic GJM (CLIK K = 3)": {"gjm": "hydrodynamic"},
    "equilibrium-aware Jacobian (CLIK K = 3)": {"jacobian": "equilibrium"},
    "stabilize=True + equilibrium-aware Jacobian": {"stabilize": True, "jacobian": "equilibrium"},
    "stable-hydro-no-thrusters (stabilize, hydrodynamic GJM, K = 6)": {
        "stabilize": True, "gjm": "hydrodynamic", "position_gain": HYDRO_CLIK_GAIN,
    },
    "stable-hydro-damped (the same, velocity damping D = 8, k = 0.15)": DAMPED_ARM,
    "stable-hydro-quasi-static (the same, quasi-static secondary task b = 0.3)": {
        **DAMPED_ARM, "quasi_static_weight": QUASI_STATIC_WEIGHT,
    },
}
DAMPED = "stable-hydro-damped (the same, velocity damping D = 8, k = 0.15)"
QUASI_STATIC = "stable-hydro-quasi-static (the same, quasi-static secondary task b = 0.3)"


def maneuver_end(size_scale: float) -> np.ndarray:
    """Joint positions at the end of the thesis maneuver (position feedback, no restoring
    forces, 8 s)."""
    maneuver = trajectories.thesis_maneuver(size_scale=size_scale)
    env = TrackEnv(trajectory=maneuver, hydrostatics=False, episode_seconds=8.0)
    record = rollout(ReferencePolicy(env, attitude_damping=False), env, seed=0)
    return record.joint_positions[-1]


def configurations(count: int, seed: int = 0) -> dict[str, np.ndarray]:
    rng = np.random.default_rng(seed)
    named = {
        "q0 (eq. 4.3)": np.array(mjcf.keyframe_joint_positions("twitch")),
        "end of half-size maneuver": maneuver_end(0.5),
        "end of thesis maneuver": maneuver_end(1.0),
    }
    named.update({f"random {k}": rng.uniform(-0.4, 0.4, 8) for k in range(count)})
    return named


def largest(env, q, **policy_kwargs):
    policy = ReferencePolicy(env, **{"attitude_damping": False, **policy_kwargs})
    jacobian, _ = linearize(env, policy, q)
    return modes(jacobian, env.dt)


def main() -> None:
    parser = argparse.ArgumentParser(description=__doc__.split("\n\n")[0])
    parser.add_argument("--random", type=int, default=20, help="random hold configurations")
    parser.add_argument("--out", default="docs/stability", help="folder for the figures")
    parser.add_argument("--episodes", type=int, default=12, help="random-trajectory episodes")
    parser.add_argument("--config-seed", type=int, default=0,
                        help="seed of the random hold configurations (0 chose the gains)")
    args = parser.parse_args()
    env = hold_env(hydrostatics=True)
    configs = configurations(args.random, args.config_seed)
    print(
        "| configuration | controller | largest growth rate [1/s] | period [s] | dominant states |"
    )
    print("| --- | --- | --- | --- | --- |")
    rates = {name: [] for name in VARIANTS}
    tops = {name: [] for name in VARIANTS}
    spectra = {}
    for config_name, q in configs.items():
        for variant, kwargs in VARIANTS.items():
            result = largest(env, q, **kwargs)
            top = result[0]
            rates[variant].append(top.growth_rate)
            tops[variant].append(top)
            if config_name == "end of half-size maneuver":
                spectra[variant] = result
            if config_name.startswith("random") and config_name != "random 0":
                continue
            states = ", ".join(name for name, _ in top.shape[:3])
            print(
                f"| {config_name} | {variant} | {top.growth_rate:+.3f} | {top.period:.2f} | "
                f"{states} |"
            )
    print(f"\nOver all {len(configs)} configurations (neutral: within +-{NEUTRAL_TOLERANCE}/s):")
    print("| controller | largest growth rate [1/s] | median | configurations above +0.02/s |")
    print("| --- | --- | --- | --- |")
    for variant, values in rates.items():
        values = np.array(values)
        print(f"| {variant} | {values.max():+.3f} | {np.median(values):+.3f} | "
              f"{int((values > 0.02).sum())} of {len(values)} |")
    for variant in (DAMPED, QUASI_STATIC):
        loop_gain_report(env, configs, variant, tops[variant])
    gains = (0.3, 1.0, 3.0, 10.0)
    half = configs["end of half-size maneuver"]
    print("\n| K [1/s] | thesis | stabilize=True |\n| --- | --- | --- |")
    by_gain = {}
    for gain in gains:
        thesis = largest(env, half, position_gain=gain)[0].growth_rate
        stable = largest(env, half, position_gain=gain, stabilize=True)[0].growth_rate
        by_gain[gain] = (thesis, stable)
        print(f"| {gain:g} | {thesis:+.3f} | {stable:+.3f} |")
    write_figures(Path(args.out), spectra, by_gain)
    random_trajectories(args.episodes)


def loop_gain_report(env, configs: dict[str, np.ndarray], variant: str, tops: list) -> None:
    """A controller's growing holds (their fastest mode: rate, period, dominant states)
    against the sign of its quasi-static loop gains."""
    policy = ReferencePolicy(env, **{"attitude_damping": False, **VARIANTS[variant]})
    smallest = {name: float(quasi_static_loop_gains(env, policy, q).real.min())
                for name, q in configs.items()}
    top = dict(zip(configs, tops, strict=True))
    growing = {name for name, mode in top.items() if mode.growth_rate > 0.02}
    negative = {name for name, gain in smallest.items() if gain < 0.0}
    print(f"\n{variant}: {len(negative)} of {len(configs)} holds have a quasi-static loop "
          f"gain J_eq J# with a negative real part, {len(negative & growing)} of them grow "
          f"(> +0.02/s); {len(growing - negative)} growing holds have none.")
    print("| configuration | largest growth rate [1/s] | period [s] | dominant states | "
          "smallest Re eig(J_eq J#) |")
    print("| --- | --- | --- | --- | --- |")
    for name in sorted(negative | growing, key=lambda n: smallest[n]):
        mode = top[name]
        states = ", ".join(state for state, _ in mode.shape[:3])
        print(f"| {name} | {mode.growth_rate:+.3f} | {mode.period:.2f} | {states} | "
              f"{smallest[name]:+.3f} |")


def random_trajectories(episodes: int) -> None:
    """The default controller against stabilize=True on random reachable trajectories with
    restoring forces and realistic sensor noise (seeds 100, 101, ...)."""
    env = TrackEnv(trajectory="random", sensor_noise="realistic")
    print(f"\nRandom trajectories, restoring forces, realistic noise, {episodes} episodes:")
    print("| controller | mean RMS [cm] | max RMS [cm] | thruster energy [J] | joint energy [J] |")
    print("| --- | --- | --- | --- | --- |")
    for name, kwargs in (("default", {}), ("stabilize=True", {"stabilize": True})):
        result = evaluate(ReferencePolicy(env, **kwargs), env, episodes=episodes, seed=100)
        worst = max(episode["rms_position_error_m"] for episode in result["episodes"])
        print(
            f"| {name} | {result['rms_position_error_m'] * 100:.2f} | {worst * 100:.2f} | "
            f"{result['thruster_energy']:.0f} | {result['joint_energy']:.1f} |"
        )


def write_figures(out: Path, spectra: dict, by_gain: dict) -> None:
    import matplotlib

    matplotlib.use("Agg")
    import matplotlib.pyplot as plt

    out.mkdir(parents=True, exist_ok=True)
    figure, axis = plt.subplots(figsize=(10, 4))
    for (variant, result), marker in zip(spectra.items(), itertools.cycle("ox+sD^v<>")):
        rates = np.array([mode.growth_rate for mode in result])
        frequencies = np.array(
            [2 * np.pi / mode.period if np.isfinite(mode.period) else 0.0 for mode in result]
        )
        keep = rates > -5.0
        axis.plot(rates[keep], frequencies[keep], marker, label=variant, alpha=0.8)
        axis.plot(
            rates[keep], -frequencies[keep], marker, alpha=0.8, color=axis.lines[-1].get_color()
        )
    axis.axvline(0.0, color="k", lw=0.8)
    axis.set(
        xlabel="growth rate Re(s) [1/s]",
        ylabel="Im(s) [rad/s]",
        title="closed-loop eigenvalues, hold at the end of the half-size maneuver",
    )
    axis.legend(fontsize=7, loc="upper left", bbox_to_anchor=(1.01, 1.0))
    figure.tight_layout()
    figure.savefig(out / "eigenvalues.png", dpi=110)
    plt.close(figure)

    figure, axis = plt.subplots(figsize=(6, 3.5))
    gains = list(by_gain)
    axis.plot(gains, [by_gain[g][0] for g in gains], "o-", label="thesis")
    axis.plot(gains, [by_gain[g][1] for g in gains], "s-", label="stabilize=True")
    axis.axhline(0.0, color="k", lw=0.8)
    axis.set_xscale("log")
    axis.set(xlabel="CLIK gain K [1/s]", ylabel="largest growth rate [1/s]")
    axis.legend()
    figure.tight_layout()
    figure.savefig(out / "gain.png", dpi=110)
    plt.close(figure)
    print(f"\nwrote {out / 'eigenvalues.png'}, {out / 'gain.png'}")


if __name__ == "__main__":
    main()
