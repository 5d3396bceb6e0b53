#!/usr/bin/env python3
"""Cross-check of graspmatch's physics trial in MuJoCo, an independent engine.

Reads what `graspmatch experiment physics-export --out X.json` wrote (the same convex parts,
poses, masses, frictions, gripper boxes and trial phases the rapier trial used), runs each
grasp's trial in MuJoCo, and prints the agreement with rapier: a confusion table, the share
of agreeing outcomes, Cohen's kappa, per family and per outcome. With --out it writes the
per-grasp results as JSON and the summary as Markdown beside it.

    pip install mujoco numpy
    graspmatch experiment physics-export --objects TEST... --out crosscheck.json
    python3 scripts/mujoco_crosscheck.py crosscheck.json --out crosscheck-mujoco.json

The trial, as in crates/graspmatch-physics/src/trial.rs: the open gripper at the grasp pose
(a kinematic palm driven like a robot's wrist, two fingers on slide joints, each pushed by a
velocity servo whose force saturates at the squeeze) closes until both fingers stop, squeezes
0.1 s, lifts 15 cm with a half-cosine profile, shakes (sway, bob, twist about the approach
axis) and holds. Held: the object rose at least a quarter of the lift, both fingers touch
it and the table does not. Contact softness is MuJoCo's default unless --solref is given.
"""

import argparse
import json
import math
import sys
from collections import Counter, defaultdict

try:
    import mujoco
    import numpy as np
except ImportError as e:  # pragma: no cover - a clear message, not a trace
    sys.exit(f"mujoco_crosscheck.py: {e}: pip install mujoco numpy")


def quat_wxyz(xyzw):
    x, y, z, w = xyzw
    return [w, x, y, z]


def fmt(v):
    return " ".join(f"{c:.6g}" for c in v)


def model_xml(obj, grasp, gripper, trial, solref, impratio=10.0):
    """The MJCF of one trial: table, object (its convex parts), gripper at the grasp."""
    hulls = obj["hulls"]
    assets = "\n".join(
        f'<mesh name="h{i}" vertex="{fmt([c for p in h for c in p])}"/>' for i, h in enumerate(hulls)
    )
    fric = obj["friction"]
    contact = f'solref="{solref}"' if solref else ""
    geoms = "\n".join(
        f'<geom type="mesh" mesh="h{i}" density="{obj["density_kg_m3"]}" '
        f'friction="{fric} 0.005 0.0001" {contact} condim="4"/>'
        for i in range(len(hulls))
    )
    wfo = obj["world_from_object"]
    pose = grasp["pose"]

    def box(lo_hi):
        lo, hi = lo_hi
        centre = [(a + b) / 2 for a, b in zip(lo, hi)]
        half = [(b - a) / 2 for a, b in zip(lo, hi)]
        return centre, half

    pc, ph = box(gripper["palm"])
    fingers = []
    for side, f in enumerate(gripper["fingers"]):
        fc, fh = box(f)
        axis = "0 1 0" if side == 0 else "0 -1 0"
        fingers.append(
            f'<body name="f{side}" pos="{fmt(fc)}" gravcomp="1">'
            f'<joint name="j{side}" type="slide" axis="{axis}" range="0 {gripper["travel_m"]}" '
            f'limited="true" damping="0"/>'
            f'<geom name="g{side}" type="box" size="{fmt(fh)}" mass="{grasp["finger_mass_kg"]}" '
            f'friction="{trial["pad_friction"]} 0.005 0.0001" {contact} condim="4"/></body>'
        )
    force = grasp["grip_force_n"]
    # A velocity servo that pushes with exactly the squeeze when stalled: a stiffer one
    # (rapier's joint motor) saturates and chatters under MuJoCo's force clamp.
    kv = force / trial["close_speed_m_s"]
    # The wrist: a free body welded to a kinematic target the trial moves (fingers under a
    # mocap body itself neither squeeze nor carry in MuJoCo).
    return f"""
<mujoco>
  <option timestep="{trial['timestep_s']}" gravity="0 0 -9.81" cone="elliptic" impratio="{impratio}" integrator="implicitfast"/>
  <asset>{assets}</asset>
  <worldbody>
    <geom name="table" type="plane" size="2 2 0.01" friction="{fric} 0.005 0.0001" {contact}/>
    <body name="object" pos="{fmt(wfo['position'])}" quat="{fmt(quat_wxyz(wfo['orientation']))}">
      <freejoint/>
      {geoms}
    </body>
    <body name="target" mocap="true" pos="{fmt(pose['position'])}" quat="{fmt(quat_wxyz(pose['orientation']))}"/>
    <body name="hand" pos="{fmt(pose['position'])}" quat="{fmt(quat_wxyz(pose['orientation']))}" gravcomp="1">
      <freejoint/>
      <geom name="palm" type="box" pos="{fmt(pc)}" size="{fmt(ph)}" mass="1" {contact}/>
      {''.join(fingers)}
    </body>
  </worldbody>
  <equality><weld body1="target" body2="hand" solref="0.002 1"/></equality>
  <contact><exclude body1="world" body2="hand"/></contact>
  <actuator>
    <velocity joint="j0" kv="{kv}" forcerange="{-force} {force}" forcelimited="true"/>
    <velocity joint="j1" kv="{kv}" forcerange="{-force} {force}" forcelimited="true"/>
  </actuator>
</mujoco>"""


def quat_mul(a, b):
    res = np.zeros(4)
    mujoco.mju_mulQuat(res, np.asarray(a, float), np.asarray(b, float))
    return res


def axis_angle_quat(axis, angle):
    res = np.zeros(4)
    mujoco.mju_axisAngle2Quat(res, np.asarray(axis, float), angle)
    return res


def run(obj, grasp, gripper, trial, solref, impratio):
    m = mujoco.MjModel.from_xml_string(model_xml(obj, grasp, gripper, trial, solref, impratio))
    d = mujoco.MjData(m)
    dt = m.opt.timestep
    obj_body = m.body("object").id
    table = m.geom("table").id
    finger_geoms = [m.geom("g0").id, m.geom("g1").id]
    object_geoms = {g for g in range(m.ngeom) if m.geom_bodyid[g] == obj_body}
    start_pos = np.array(grasp["pose"]["position"], float)
    start_quat = np.array(quat_wxyz(grasp["pose"]["orientation"]), float)
    d.ctrl[:] = trial["close_speed_m_s"]
    travel = gripper["travel_m"]

    def touching():
        f, plane = [False, False], False
        for i in range(d.ncon):
            c = d.contact[i]
            pair = {c.geom1, c.geom2}
            if pair & object_geoms:
                other = (pair - object_geoms) or pair
                for k, g in enumerate(finger_geoms):
                    if g in other:
                        f[k] = True
                if table in other:
                    plane = True
        return f, plane

    def steps_for(s):
        return max(1, math.ceil(s / dt))

    def set_hand(pos, quat):
        d.mocap_pos[0] = pos
        d.mocap_quat[0] = quat

    set_hand(start_pos, start_quat)
    mujoco.mj_forward(m, d)
    com0 = d.xipos[obj_body].copy()
    # Close until both fingers stop for 25 ms.
    close_max = steps_for(0.5 * (2 * travel + 0.001) / trial["close_speed_m_s"] + 0.3)
    still = 0
    for i in range(close_max):
        mujoco.mj_step(m, d)
        speed = max(abs(d.qvel[m.jnt_dofadr[m.joint(f"j{k}").id]]) for k in range(2))
        still = still + 1 if (i * dt > 0.03 and speed < 0.1 * trial["close_speed_m_s"]) else 0
        if still * dt >= 0.025:
            break
    for _ in range(steps_for(trial["squeeze_s"])):
        mujoco.mj_step(m, d)
    q = [d.qpos[m.jnt_qposadr[m.joint(f"j{k}").id]] for k in range(2)]
    fingers, _ = touching()
    if all(o > travel - 0.0002 for o in q) or not all(fingers):
        return "missed", float(d.xipos[obj_body][2] - com0[2])
    untouched = 0

    def lost():
        nonlocal untouched
        f, _ = touching()
        untouched = 0 if any(f) else untouched + 1
        return untouched * dt > 0.1

    lift_steps = steps_for(trial["lift_s"])
    for i in range(1, lift_steps + 1):
        s = 0.5 * (1 - math.cos(math.pi * i / lift_steps))
        set_hand(start_pos + np.array([0, 0, trial["lift_m"] * s]), start_quat)
        mujoco.mj_step(m, d)
        if lost():
            return "dropped", float(d.xipos[obj_body][2] - com0[2])
    lifted = start_pos + np.array([0, 0, trial["lift_m"]])
    omega = 2 * math.pi * trial["shake_frequency_hz"]
    shake_steps = steps_for(trial["shake_cycles"] / trial["shake_frequency_hz"])
    approach = np.zeros(3)
    mujoco.mju_rotVecQuat(approach, np.array([1.0, 0, 0]), start_quat)
    amp = trial["shake_amplitude_m"]
    for i in range(1, shake_steps + 1):
        t = i * dt
        sway = np.array([amp * math.sin(omega * t), 0, 0.5 * amp * math.sin(2 * omega * t)])
        twist = axis_angle_quat(approach, math.radians(trial["shake_twist_deg"]) * math.sin(omega * t))
        set_hand(lifted + sway, quat_mul(twist, start_quat))
        mujoco.mj_step(m, d)
        if lost():
            return "dropped", float(d.xipos[obj_body][2] - com0[2])
    set_hand(lifted, start_quat)
    for _ in range(steps_for(trial["hold_s"])):
        mujoco.mj_step(m, d)
    rise = float(d.xipos[obj_body][2] - com0[2])
    f, plane = touching()
    held = rise >= trial["min_lift_share"] * trial["lift_m"] and all(f) and not plane
    return ("held" if held else "dropped"), rise


def kappa(pairs):
    n = len(pairs)
    if n == 0:
        return float("nan")
    agree = sum(a == b for a, b in pairs) / n
    pa = sum(a for a, _ in pairs) / n
    pb = sum(b for _, b in pairs) / n
    pe = pa * pb + (1 - pa) * (1 - pb)
    return (agree - pe) / (1 - pe) if pe < 1 else 1.0


def summary(results, objects, title):
    pairs = [(r["rapier"] == "held", r["mujoco"] == "held") for r in results]
    n = len(pairs)
    lines = [f"# {title}", ""]
    if n == 0:
        return "\n".join(lines + ["no grasps"]) + "\n"
    agree = sum(a == b for a, b in pairs) / n
    lines += [
        f"{n} grasps of {len({r['object'] for r in results})} objects; held in rapier "
        f"{sum(a for a, _ in pairs)}, in MuJoCo {sum(b for _, b in pairs)}; the same verdict "
        f"for **{agree:.1%}**, Cohen's kappa **{kappa(pairs):.2f}**.",
        "",
        "| rapier \\ MuJoCo | held | not held |",
        "|---|---|---|",
        f"| held | {sum(a and b for a, b in pairs)} | {sum(a and not b for a, b in pairs)} |",
        f"| not held | {sum(b and not a for a, b in pairs)} | {sum(not a and not b for a, b in pairs)} |",
        "",
        "| family | grasps | agree | held rapier | held MuJoCo |",
        "|---|---|---|---|---|",
    ]
    by = defaultdict(list)
    for r, p in zip(results, pairs):
        by[objects[r["object"]]["family"]].append(p)
    for fam in sorted(by):
        ps = by[fam]
        lines.append(
            f"| {fam} | {len(ps)} | {sum(a == b for a, b in ps) / len(ps):.2f} | "
            f"{sum(a for a, _ in ps)} | {sum(b for _, b in ps)} |"
        )
    outcomes = Counter((r["rapier"], r["mujoco"]) for r in results)
    lines += ["", "Outcomes (rapier, MuJoCo): " + ", ".join(f"{a}/{b} {c}" for (a, b), c in sorted(outcomes.items()))]
    return "\n".join(lines) + "\n"


def main():
    ap = argparse.ArgumentParser(description=__doc__.split("\n")[0])
    ap.add_argument("export", help="the JSON `graspmatch experiment physics-export` wrote")
    ap.add_argument("--out", help="write per-grasp results (JSON) and a Markdown summary beside it")
    ap.add_argument("--solref", default="0.004 1",
                    help="MuJoCo contact solref of every geom (time constant, damping ratio): MuJoCo's "
                         "own 0.02 sinks a 40 N squeeze 7 mm into a box; '' keeps it")
    ap.add_argument("--impratio", type=float, default=10.0,
                    help="MuJoCo's frictional-to-normal impedance ratio (1 lets pads creep under load)")
    ap.add_argument("--limit", type=int, default=0, help="only the first N grasps")
    ap.add_argument("--skip-between-pads", action="store_true",
                    help="leave out grasps whose rapier trial squeezed the clipped mesh instead of the parts")
    a = ap.parse_args()
    try:
        with open(a.export) as f:
            data = json.load(f)
    except (OSError, ValueError) as e:
        sys.exit(f"mujoco_crosscheck.py: {a.export}: {e}")
    grasps = data["grasps"]
    if a.skip_between_pads:
        grasps = [g for g in grasps if not g["between_pads"]]
    if a.limit:
        grasps = grasps[: a.limit]
    results = []
    for i, g in enumerate(grasps):
        obj = data["objects"][g["object"]]
        outcome, rise = run(obj, g, data["gripper"], data["trial"], a.solref, a.impratio)
        results.append({**g, "mujoco": outcome, "mujoco_rise_m": rise})
        if (i + 1) % 50 == 0:
            print(f"{i + 1}/{len(grasps)}", file=sys.stderr)
    title = "Physics cross-check: rapier (the project's trial) against MuJoCo " + mujoco.__version__
    title += f", impratio {a.impratio:g}"
    if a.solref:
        title += f", solref {a.solref}"
    md = summary(results, data["objects"], title)
    print(md)
    if a.out:
        with open(a.out, "w") as f:
            json.dump(results, f)
        with open(a.out.rsplit(".", 1)[0] + ".md", "w") as f:
            f.write(md)


if __name__ == "__main__":
    main()
