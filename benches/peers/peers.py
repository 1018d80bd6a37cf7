"""Python side of scripts/bench_vs_peers.sh (run by the script in its venv).

    peers.py states URDF N SEED OUT      the shared states (both controllers read them)
    peers.py mjcf URDF OUT               the MuJoCo model: the URDF + a capsule on link 4
    peers.py ik URDF TOOL STATES PASSES  pink's and mink's velocity-IK step, timed
    peers.py report DIR TSID_V MUJOCO_V  the checks and tables, from the outputs in DIR

States (`<set> q_1 … q_n q̇_1 … q̇_n t_1 … t_n`, one a line): set `free` (N states, q
uniform inside the position limits less the 0.05-rad margin of both controllers' bounds,
q̇ uniform in ±0.5 rad/s) and `near` (N states: one joint, drawn at random, between 0.005
and 0.06 rad inside its margin on a side drawn at random and moving towards that limit at
0.5–0.95 of its velocity limit; the others as in `free`). `t` is the state's target: q moved
by up to ±0.05 rad per joint (kept inside the margin); both controllers take the tool pose
at `t` as the pose task's reference and `t` as the posture's, so that a task error is what
a tracking controller sees (centimetres), not the metres between random states.
"""

import math
import random
import statistics
import sys
import time
import xml.etree.ElementTree as ET

MARGIN = 0.05


def joint_limits(urdf):
    """(lower, upper, velocity) of the URDF's revolute and prismatic joints, in file order."""
    out = []
    for j in ET.parse(urdf).getroot().iter("joint"):
        if j.get("type") in ("revolute", "prismatic"):
            lim = j.find("limit")
            out.append((float(lim.get("lower")), float(lim.get("upper")), float(lim.get("velocity"))))
    return out


def states(urdf, n, seed, out):
    lims = joint_limits(urdf)
    rng = random.Random(seed)

    def free():
        q = [rng.uniform(lo + MARGIN, hi - MARGIN) for lo, hi, _ in lims]
        qd = [rng.uniform(-0.5, 0.5) for _ in lims]
        return q, qd

    def line(kind, q, qd):
        t = [min(max(x + rng.uniform(-0.05, 0.05), lo + MARGIN), hi - MARGIN) for x, (lo, hi, _) in zip(q, lims)]
        return kind + " " + " ".join(f"{x:.17g}" for x in q + qd + t) + "\n"

    with open(out, "w") as f:
        for _ in range(n):
            f.write(line("free", *free()))
        for _ in range(n):
            q, qd = free()
            j = rng.randrange(len(lims))
            lo, hi, vmax = lims[j]
            inside = rng.uniform(0.005, 0.06)
            speed = rng.uniform(0.5, 0.95) * vmax
            if rng.random() < 0.5:
                q[j], qd[j] = hi - MARGIN - inside, speed
            else:
                q[j], qd[j] = lo + MARGIN + inside, -speed
            f.write(line("near", q, qd))


def mjcf(urdf, out):
    """The URDF as MuJoCo loads it, arm geoms colliding with nothing but the capsule, and a
    capsule (the forearm of our benches: radius 4 cm, half-length 11 cm, 1000 kg/m³) across
    the top of link 4 at q0 = (0, π/2, 0, …), on three slide joints whose springs
    (1000 N/m, critically damped, gravity compensated) hold it 1 cm below touch: ours is
    the same capsule on a 1000 N/m coupling, rotations free."""
    import mujoco
    import numpy as np

    spec = mujoco.MjSpec.from_file(urdf)
    for g in spec.geoms:
        g.contype, g.conaffinity = 1, 0
    m = spec.compile()
    d = mujoco.MjData(m)
    d.qpos[:] = 0.0
    d.qpos[1] = math.pi / 2
    mujoco.mj_kinematics(m, d)
    b = m.body("link_4").id
    top = d.xpos[b] + d.xmat[b].reshape(3, 3) @ np.array([0.0, 0.0, 0.095]) + np.array([0.0, 0.0, 0.065])
    radius, half = 0.04, 0.11
    mass = 1000.0 * (math.pi * radius**2 * 2 * half + 4.0 / 3.0 * math.pi * radius**3)
    k = 1000.0
    body = spec.worldbody.add_body(name="press", pos=[top[0], top[1], top[2] + radius], gravcomp=1.0)
    for axis, name in (([1, 0, 0], "px"), ([0, 1, 0], "py"), ([0, 0, 1], "pz")):
        body.add_joint(
            name=name,
            type=mujoco.mjtJoint.mjJNT_SLIDE,
            axis=axis,
            stiffness=k,
            damping=2.0 * math.sqrt(k * mass),
            springref=-0.01 if name == "pz" else 0.0,
        )
    body.add_geom(
        type=mujoco.mjtGeom.mjGEOM_CAPSULE,
        size=[radius, half, 0],
        quat=[math.cos(math.pi / 4), math.sin(math.pi / 4), 0, 0],
        density=1000.0,
        contype=0,
        conaffinity=1,
    )
    spec.compile()
    with open(out, "w") as f:
        f.write(spec.to_xml())


def read_states(path):
    sets = {}
    for line in open(path):
        w = line.split()
        if w:
            n = (len(w) - 1) // 3
            x = [float(v) for v in w[1:]]
            sets.setdefault(w[0], []).append((x[:n], x[n : 2 * n], x[2 * n :]))
    return sets


def ik(urdf, tool, states_path, passes):
    """One velocity-IK step of pink and of mink (tool pose task, cost 1, + posture, cost
    1e-3, at the state's target; the QP solved by quadprog), timed per call
    (perf_counter_ns) from Python: `pink <ns> …`, `mink <ns> …` per pass. No dynamics: for
    orientation only."""
    import numpy as np

    free = [(np.array(q), np.array(t)) for q, _, t in read_states(states_path)["free"]]
    dt = 1e-3
    rows = []
    try:
        import pinocchio as pin
        import pink
        from pink.tasks import FrameTask, PostureTask

        model = pin.buildModelFromUrdf(urdf)
        data = model.createData()
        ee = FrameTask(tool, position_cost=1.0, orientation_cost=1.0)
        post = PostureTask(cost=1e-3)
        targets = [pink.Configuration(model, data, t).get_transform_frame_to_world(tool).copy() for _, t in free]

        def pink_target(i):
            ee.set_target(targets[i])
            post.set_target(free[i][1])

        def pink_step(q):
            return pink.solve_ik(pink.Configuration(model, data, q), [ee, post], dt, solver="quadprog")

        rows.append(("pink", pink_target, pink_step, f"pink {pink.__version__}, pin {pin.__version__}"))
    except Exception as e:  # noqa: BLE001 - an optional row: say why it is missing
        print(f"# pink row skipped: {e}", file=sys.stderr)
    try:
        import mink
        import mujoco

        mj = mujoco.MjModel.from_xml_path(urdf)
        cfg = mink.Configuration(mj)
        body = mj.body(mj.nbody - 1).name  # the tool, fused into link_7 by MuJoCo's import
        mee = mink.FrameTask(body, "body", position_cost=1.0, orientation_cost=1.0)
        mpost = mink.PostureTask(mj, cost=1e-3)
        mtargets = []
        for _, t in free:
            cfg.update(t)
            mtargets.append(cfg.get_transform_frame_to_world(body, "body"))

        def mink_target(i):
            mee.set_target(mtargets[i])
            mpost.set_target(free[i][1])

        def mink_step(q):
            cfg.update(q)
            return mink.solve_ik(cfg, [mee, mpost], dt, solver="quadprog")

        version = getattr(mink, "__version__", None) or __import__("importlib.metadata").metadata.version("mink")
        rows.append(("mink", mink_target, mink_step, f"mink {version}, mujoco {mujoco.__version__}"))
    except Exception as e:  # noqa: BLE001
        print(f"# mink row skipped: {e}", file=sys.stderr)
    for name, target, step, version in rows:
        print(f"version {name} {version}")
        for p in range(passes + 1):
            ts = []
            for i, (q, _) in enumerate(free):
                target(i)
                t0 = time.perf_counter_ns()
                v = step(q)
                ts.append(time.perf_counter_ns() - t0)
                if p == 0 and not np.all(np.isfinite(v)):
                    sys.exit(f"{name}: a non-finite velocity")
            if p > 0:
                print(name, " ".join(str(t) for t in ts))


def parse(paths):
    """Per kernel: the samples of each process (a list per file); and the other lines."""
    times, other = {}, []
    for i, path in enumerate(paths):
        for line in open(path):
            w = line.split()
            if not w:
                continue
            if w[0] in ("check", "active", "status", "infeasible", "contacts", "version", "mask"):
                other.append(w)
            else:
                times.setdefault(w[0], {}).setdefault(i, []).extend(float(x) for x in w[1:])
    return times, other


def stats(per_process):
    """(median, p99, best process's median) of all samples (ns)."""
    xs = sorted(x for p in per_process.values() for x in p)
    p99 = xs[min(len(xs) - 1, int(0.99 * len(xs)))]
    return statistics.median(xs), p99, min(statistics.median(p) for p in per_process.values())


def where(per_process, mask):
    """The samples of each process at the calls `mask` marks: a process's samples are its
    passes one after another, each pass one call per state of the set in the mask's order."""
    n = len(mask)
    return {p: [x for j, x in enumerate(xs) if mask[j % n]] for p, xs in per_process.items()}


def report(d, versions):
    import glob

    side = lambda name: parse(sorted(glob.glob(f"{d}/{name}.[0-9]*")))
    tsid_t, tsid_o = side("tsid")
    ours_t, ours_o = side("ours_ctrl")
    mj_t, mj_o = side("mujoco")
    eng_t, eng_o = side("ours_engine")
    ik_t, ik_o = side("ik")
    # --- results checked before the figures ---
    g_tsid = {w[1]: [float(x) for x in w[2:]] for w in tsid_o if w[0] == "check"}
    g_ours = {w[1]: [float(x) for x in w[2:]] for w in ours_o if w[0] == "check"}
    err = 0.0
    for k, a in g_tsid.items():
        b = g_ours[k]
        err = max(err, max(abs(x - y) for x, y in zip(a, b)) / max(1.0, max(abs(x) for x in b)))
    if not g_tsid or err > 1e-6:
        sys.exit(f"TSID's τ at rest differs from our RNEA gravity (relative {err:.1e})")
    first = lambda lines, tag: {w[1]: w[2:] for w in lines if w[0] == tag}
    t_active, o_active = first(tsid_o, "active"), first(ours_o, "active")
    t_status, o_infeasible = first(tsid_o, "status"), first(ours_o, "infeasible")
    contacts = {**first(mj_o, "contacts"), **first(eng_o, "contacts")}
    print(
        f"checked: TSID's τ at rest = our RNEA gravity at {len(g_tsid)} states (largest difference "
        f"{err:.1e} relative); our τ finite at every state; one contact at every timed step "
        + ", ".join(f"{k} {v[0]}–{v[1]}" for k, v in contacts.items())
    )
    pct = lambda a: f"{100 * int(a[0]) / int(a[1]):.0f} %"
    us = lambda x: f"{x / 1000:.2f}"

    def row(label, ours, peer, note=""):
        om, op, ob = stats(ours)
        pm, pp, pb = stats(peer)
        print(f"| {label} | **{om / pm:.2f}×** | {ob / pb:.2f}× | {us(pm)} / {us(pp)} | {us(om)} / {us(op)} | {note} |")

    print()
    print(f"Controller step, robots/lwr4.urdf, tool frame `tool` ({versions['tsid']}, C++ -O3, eiquadprog-fast)")
    print()
    print("| task set (ours: 2 strict levels; TSID: 1 weighted level) | ratio | best process | TSID median / p99 (µs) | nullspace median / p99 (µs) | bound active: TSID / ours |")
    print("|---|---|---|---|---|---|")
    rows = [
        ("pose + posture, no bounds (random states)", "free", "free"),
        ("position + posture, no bounds (random states)", "position", "position"),
        ("+ bounds (random states): TSID PosVelAcc + actuation; ours `[controller.limits]` all", "bounds", "bounds"),
        ("+ bounds, binding (near a limit, moving to it)", "bounds_binding", "bounds_binding"),
        ("+ bounds (random): TSID TaskJointBounds + actuation", "bounds", "jbounds"),
        ("+ bounds, binding: TSID TaskJointBounds + actuation", "bounds_binding", "jbounds_binding"),
    ]
    for label, ours, peer in rows:
        note = f"{pct(t_active[peer])} / {pct(o_active[ours])}"
        if int(t_status[peer][0]):
            note += f"; TSID not optimal in {t_status[peer][0]}"
        if int(o_infeasible[ours][0]):
            note += f"; ours infeasible (torque rows kept) in {o_infeasible[ours][0]}"
        row(label, ours_t[ours], tsid_t[peer], note)
    # The binding rows again, over the states where both controllers had a bound active:
    # the comparison of two bounded solves that both do their bounded work.
    t_mask, o_mask = first(tsid_o, "mask"), first(ours_o, "mask")
    both_rows = [
        ("+ bounds, a bound active in both (`near` states)", "bounds_binding", "bounds_binding"),
        ("+ bounds, a bound active in both: TSID TaskJointBounds + actuation", "bounds_binding", "jbounds_binding"),
    ]
    for label, ours, peer in both_rows:
        both = [a == "1" and b == "1" for a, b in zip(t_mask[peer][0], o_mask[ours][0])]
        if not any(both):
            print(f"| {label} | — | — | — | — | no state of {len(both)} |")
            continue
        row(label, where(ours_t[ours], both), where(tsid_t[peer], both), f"{sum(both)} of {len(both)} states")
    print()
    print(f"Engine, the same URDF, a capsule pressing on link 4 ({versions['mujoco']}; ours: Rapier, 4 substeps of 0.25 ms per 1-ms step)")
    print()
    print("| step, per 1 ms simulated | ratio | best process | MuJoCo median / p99 (µs) | nullspace median / p99 (µs) | MuJoCo |")
    print("|---|---|---|---|---|---|")
    row("our engine step vs mj_step at 1 ms", eng_t["engine"], mj_t["mj_1ms"], "MuJoCo 1 × 1 ms")
    row("our engine step vs mj_step at 0.25 ms", eng_t["engine"], mj_t["mj_4x025"], "MuJoCo 4 × 0.25 ms")
    row("our whole step (controller `free` + engine) vs mj_step at 1 ms", eng_t["whole"], mj_t["mj_1ms"], "1 × 1 ms")
    row("our whole step vs mj_step at 0.25 ms", eng_t["whole"], mj_t["mj_4x025"], "4 × 0.25 ms")
    if ik_t:
        print()
        print("Velocity IK, no dynamics (Python, for orientation): tool pose + posture, quadprog")
        print()
        print("| peer | our `free` step / its step | its median / p99 (µs) |")
        print("|---|---|---|")
        om = stats(ours_t["free"])[0]
        ver = {w[1]: " ".join(w[2:]) for w in ik_o if w[0] == "version"}
        for name, t in ik_t.items():
            m, p99, _ = stats(t)
            print(f"| {ver.get(name, name)} | {om / m:.2f}× | {us(m)} / {us(p99)} |")


if __name__ == "__main__":
    cmd, args = sys.argv[1], sys.argv[2:]
    if cmd == "states":
        states(args[0], int(args[1]), int(args[2]), args[3])
    elif cmd == "mjcf":
        mjcf(args[0], args[1])
    elif cmd == "report":
        report(args[0], {"tsid": args[1], "mujoco": args[2]})
    elif cmd == "ik":
        ik(args[0], args[1], args[2], int(args[3]))
    else:
        sys.exit(f"unknown command {cmd}")
