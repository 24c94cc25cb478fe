"""Measure how sapien_arm's joint drives follow joint-velocity steps, and fit the actuator model
the projection backend (plugins/projected_sim) reproduces.

Each trial places the arm at a pose, commands a velocity step (all joints or one), holds it 60
physics steps, then commands zero for 40, logging q and q_dot after every physics step. The drive
targets the float64-integrated reference r (r_k = r_{k-1} + u_k dt); the fit is, per joint, a
second-order model of the tracking error e = q - r driven by the change of command:

    e_{k+1} = a1 e_k + a2 e_{k-1} + B (u_k - u_{k-1}) dt

with B (n, n): a step of one joint jolts the others through the arm's inertia (positions held
in float32, as PhysX's). B is fitted over both poses; the results say what the model leaves
(model_position_error_rad per trial, against largest_tracking_error_rad without a model).

    .venv/bin/python benchmarks/sapien_step_response.py
"""

from __future__ import annotations

import json
from pathlib import Path

import numpy as np
from results_file import write_results

from uvs_plugins.sapien_sim.geometry.scenario import PAPER_DESIRED_JOINTS, PAPER_START_JOINTS
from uvs_plugins.sapien_sim.geometry.world_config import WorldConfig
from uvs_plugins.sapien_sim.world import SimWorld

HOLD_STEPS, REST_STEPS = 60, 40
MODEL_FILE = Path(__file__).resolve().parent.parent / "plugins" / "projected_sim" / "drive_model.json"
MEASURED_WITH = ("urdf", "physics_rate_hz", "solver", "gravity_compensation", "drive_stiffness", "drive_damping")


def step_trial(world: SimWorld, q0: np.ndarray, u: np.ndarray) -> dict:
    """Logs of one velocity step: q (k, n) and q_dot (k, n) after each physics step, the
    command (k, n) each step used, and the float64 reference (k, n) the drive targeted."""
    world.place(q0)
    q, q_dot, command, reference = [world.joint_positions()], [world.joint_velocities()], [], [q0.copy()]
    ref = world.joint_positions()
    for k in range(HOLD_STEPS + REST_STEPS):
        sent = u if k < HOLD_STEPS else np.zeros_like(u)
        world.set_command(sent)
        world.step(1)
        ref = ref + sent * world.dt
        command.append(sent.copy())
        reference.append(ref.copy())
        q.append(world.joint_positions())
        q_dot.append(world.joint_velocities())
    return {"q": np.array(q), "q_dot": np.array(q_dot), "u": np.array(command), "r": np.array(reference),
            "dt": world.dt}


def lagged(x: np.ndarray, steps: int) -> np.ndarray:
    """x delayed by `steps` rows, the first row repeated (x_{k-steps})."""
    return np.vstack([np.repeat(x[:1], steps, axis=0), x])[: len(x)]


def regressors(trial: dict) -> tuple[np.ndarray, np.ndarray]:
    """(X (k, n, 2 + n), y (k, n)) for e_{k+1} = a1 e_k + a2 e_{k-1} + B du_k dt, per joint j
    (row j of B), with e = q - r and du_k the change of command at step k (all joints: the
    arm's inertia couples them)."""
    e = trial["q"] - trial["r"]
    du = np.diff(np.vstack([np.zeros_like(trial["u"][:1]), trial["u"]]), axis=0) * trial["dt"]
    n = e.shape[1]
    X = np.concatenate([np.stack([e[:-1], lagged(e, 1)[:-1]], axis=-1),
                        np.repeat(du[:, None, :], n, axis=1)], axis=-1)
    return X, e[1:]


def fit_lag(trials: list[dict]) -> dict:
    """Per joint, the least-squares (a1, a2, row of B) of the second-order error model."""
    X = np.concatenate([regressors(t)[0] for t in trials])
    y = np.concatenate([regressors(t)[1] for t in trials])
    coef = [np.linalg.lstsq(X[:, j], y[:, j], rcond=None)[0] for j in range(y.shape[1])]
    residual = [float(np.sqrt(np.mean((y[:, j] - X[:, j] @ c) ** 2))) for j, c in enumerate(coef)]
    return {"a1": [float(c[0]) for c in coef], "a2": [float(c[1]) for c in coef],
            "B": [[float(v) for v in c[2:]] for c in coef], "residual_rad": residual,
            "unmodelled_rms_rad": [float(np.sqrt(np.mean(y[:, j] ** 2))) for j in range(y.shape[1])]}


def simulate(model: dict, trial: dict) -> np.ndarray:
    """q (k, n) the fitted model gives for a trial's commands (float32 positions, as PhysX holds them)."""
    a1, a2, B = (np.array(model[key]) for key in ("a1", "a2", "B"))
    r, dt = trial["r"], trial["dt"]
    q, e_prev, e, u_prev = [trial["q"][0]], np.zeros(len(a1)), trial["q"][0] - r[0], np.zeros(len(a1))
    for k, u in enumerate(trial["u"]):
        e_next = a1 * e + a2 * e_prev + B @ (u - u_prev) * dt
        q.append((r[k + 1] + e_next).astype(np.float32).astype(np.float64))
        e_prev, e, u_prev = e, q[-1] - r[k + 1], u
    return np.array(q)


def main() -> None:
    world = SimWorld(WorldConfig())
    n, dt = world.n, world.dt
    steps = {"all joints 0.1 rad/s": np.full(n, 0.1), "all joints 1 rad/s": np.full(n, 1.0),
             "all joints -3 rad/s": np.full(n, -3.0), "mixed": np.array([0.5, -1.0, 2.0, -0.3, 1.5, -2.5]),
             "slow 1e-3 rad/s": np.full(n, 1e-3)}
    for j in range(n):
        steps[f"joint {j + 1} alone 1 rad/s"] = np.eye(n)[j]
    trials, rows = [], []
    for q0 in (PAPER_DESIRED_JOINTS, PAPER_START_JOINTS):
        for name, u in steps.items():
            t = step_trial(world, q0, u)
            trials.append(t)
            rows.append((name, t))
    model = fit_lag(trials)
    per_trial = []
    for name, t in rows:
        q_model = simulate(model, t)
        q_dot_model = np.diff(q_model, axis=0) / dt
        per_trial.append({
            "step": name,
            "largest_tracking_error_rad": float(np.abs(t["q"] - t["r"]).max()),
            "model_position_error_rad": float(np.abs(q_model - t["q"]).max()),
            "first_step_velocity_ratio": float(np.median((t["q_dot"][1] / np.where(t["u"][0] == 0, np.nan,
                                                                                  t["u"][0]))[t["u"][0] != 0])),
            "largest_q_dot_error_rad_s": float(np.abs(t["q_dot"][1:] - t["u"]).max()),
            "model_q_dot_error_rad_s": float(np.abs(q_dot_model - t["q_dot"][1:]).max()),
            "q_dot_minus_difference_rad_s": float(np.abs(np.diff(t["q"], axis=0) / dt - t["q_dot"][1:]).max()),
        })
        print(per_trial[-1])
    world.close()
    print(model)
    config = WorldConfig()
    measured_with = {key: getattr(config, key) for key in MEASURED_WITH}
    MODEL_FILE.write_text(json.dumps({"measured_with": measured_with, "a1": model["a1"], "a2": model["a2"],
                                      "B": model["B"]}, indent=1) + "\n")
    print(f"drive model written to {MODEL_FILE.name}")
    write_results("sapien_step_response", {"physics_rate_hz": 1 / dt, "model": model, "trials": per_trial,
                                           "starts": ["PAPER_DESIRED_JOINTS", "PAPER_START_JOINTS"]},
                  note="sapien_arm's default world: velocity steps held 60 physics steps then zero for 40; "
                       "model: q_{k+1} - r_{k+1-d} = a (q_k - r_{k-d}), r the float64-integrated reference")


if __name__ == "__main__":
    main()
