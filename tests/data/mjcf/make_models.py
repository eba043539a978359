"""Write the hand-made MJCF test models in this folder (run once; the XML is committed).

They are written the way MuJoCo users write tensegrities: every bar a free
body with a capsule (``fromto``) and a site at each end, every cable a
two-site spatial tendon with a stiffness and a dead band
``springlength="0 u"``; bars collide with the floor, not with each other
(contype 2, conaffinity 1). Their own rest lengths u are 95 % of the cable
lengths (a guess at a pretension, which :func:`tiso.audit` then judges).

    python tests/data/mjcf/make_models.py
"""

from __future__ import annotations

import itertools
import math
from pathlib import Path

import numpy as np

HERE = Path(__file__).parent
#: Where each bar body is put (rotation, position), once the equilibrium is known.
PLACE: dict = {}


def _quat(R):
    w = math.sqrt(max(0.0, 1 + R[0, 0] + R[1, 1] + R[2, 2])) / 2
    if w > 1e-6:
        return np.array(
            [
                w,
                (R[2, 1] - R[1, 2]) / (4 * w),
                (R[0, 2] - R[2, 0]) / (4 * w),
                (R[1, 0] - R[0, 1]) / (4 * w),
            ]
        )
    import mujoco

    q = np.zeros(4)
    mujoco.mju_mat2Quat(q, np.ascontiguousarray(R).ravel())
    return q


def settle(name, build):
    """Build the model, let tiso's forward statics find where its own rest
    lengths hold it, and write it again in that pose (so that the pose a
    test imports is a real equilibrium)."""
    import tiso

    PLACE.clear()
    build()
    from tiso.mjcf_import import read_mjcf

    mj = read_mjcf(HERE / f"{name}.xml")
    ex = mj.example
    fw = tiso.solve_forward_statics(ex.robot, ex.rest_lengths, ex.poses[0])
    assert fw.converged if hasattr(fw, "converged") else True
    T = ex.robot.check_poses(fw.pose)
    for k, b in enumerate(ex.robot.bodies):
        if not b.anchored:
            PLACE[b.name] = (T[k][:3, :3], T[k][:3, 3])
    build()
    print(name, fw)


def f(v):
    return " ".join(f"{x:.17g}" for x in np.atleast_1d(v))


def bar_body(name, a, b, *, radius=0.01, mass=None, density=None):
    c = (np.asarray(a) + np.asarray(b)) / 2
    R, t = PLACE.get(name, (np.eye(3), c))
    quat = _quat(R)
    lines = [
        f'    <body name="{name}" pos="{f(t)}" quat="{f(quat)}">',
        "      <freejoint/>",
    ]
    extra = f' mass="{mass:g}"' if mass is not None else ""
    extra += f' density="{density:g}"' if density is not None else ""
    lines.append(
        f'      <geom type="capsule" contype="2" conaffinity="1" size="{radius:g}" fromto="{f(np.asarray(a) - c)} {f(np.asarray(b) - c)}"{extra}/>'
    )
    lines.append(f'      <site name="{name}_a" pos="{f(np.asarray(a) - c)}"/>')
    lines.append(f'      <site name="{name}_b" pos="{f(np.asarray(b) - c)}"/>')
    lines.append("    </body>")
    return lines


def tendons(cables, points, stiffness):
    out = ["  <tendon>"]
    for name, s1, s2 in cables:
        length = float(np.linalg.norm(points[s1] - points[s2]))
        out.append(
            f'    <spatial name="{name}" stiffness="{stiffness:g}" springlength="0 {0.95 * length:.17g}">'
        )
        out.append(f'      <site site="{s1}"/>')
        out.append(f'      <site site="{s2}"/>')
        out.append("    </spatial>")
    out.append("  </tendon>")
    return out


def prism_points(r, z0, h, twist, phase=0.0):
    bottom = [
        np.array(
            [
                r * math.cos(phase + 2 * math.pi * i / 3),
                r * math.sin(phase + 2 * math.pi * i / 3),
                z0,
            ]
        )
        for i in range(3)
    ]
    top = [
        np.array(
            [
                r * math.cos(phase + twist + 2 * math.pi * i / 3),
                r * math.sin(phase + twist + 2 * math.pi * i / 3),
                z0 + h,
            ]
        )
        for i in range(3)
    ]
    return bottom, top


def write(name, body_lines, world_sites, cables, points, stiffness, extra=()):
    lines = [
        f'<mujoco model="{name}">',
        '  <option gravity="0 0 -9.81" timestep="0.001"/>',
        "  <worldbody>",
    ]
    lines.append('    <geom name="floor" type="plane" size="2 2 0.1" pos="0 0 -0.5"/>')
    for s, p in world_sites.items():
        lines.append(f'    <site name="{s}" pos="{f(p)}"/>')
    lines += body_lines
    lines.append("  </worldbody>")
    lines += tendons(cables, points, stiffness)
    lines += list(extra)
    lines.append("</mujoco>")
    (HERE / f"{name}.xml").write_text("\n".join(lines) + "\n")


def prism():
    """Three bars with the classic prism cables, hung by their top ends from
    three world sites and guyed below; masses from the geoms (capsules of
    density 800)."""
    bottom, top = prism_points(0.15, 0.0, 0.3, math.radians(150))
    points, body = {}, []
    for i in range(3):
        body += bar_body(f"bar{i}", bottom[i], top[i], density=800)
        points[f"bar{i}_a"], points[f"bar{i}_b"] = bottom[i], top[i]
    world = {}
    cables = []
    for i in range(3):
        j = (i + 1) % 3
        cables.append((f"bottom{i}", f"bar{i}_a", f"bar{j}_a"))
        cables.append((f"top{i}", f"bar{i}_b", f"bar{j}_b"))
        cables.append((f"side{i}", f"bar{i}_a", f"bar{j}_b"))
        world[f"hook{i}"] = top[i] * np.array([1.2, 1.2, 1.0]) + np.array([0, 0, 0.25])
        points[f"hook{i}"] = world[f"hook{i}"]
        world[f"peg{i}"] = bottom[i] * np.array([1.6, 1.6, 1.0]) + np.array(
            [0, 0, -0.1]
        )
        points[f"peg{i}"] = world[f"peg{i}"]
    for i in range(
        3
    ):  # two hangers from above, a guy from below: more cables than freedoms
        cables.append((f"hang{i}", f"hook{i}", f"bar{i}_b"))
        cables.append((f"hang{i}x", f"hook{(i + 1) % 3}", f"bar{i}_b"))
        cables.append((f"guy{i}", f"peg{i}", f"bar{i}_a"))
    write("prism", body, world, cables, points, 500.0)


def icosahedron():
    """Six bars (three orthogonal pairs), 24 cables, explicit masses, hung from three hooks."""
    L = 0.4  # bar length
    s = L / (
        1 + math.sqrt(5)
    )  # half the distance of a parallel pair: L / (2 phi), regular
    ends = []
    for axis in range(3):
        for sign in (-1, 1):
            a = np.zeros(3)
            b = np.zeros(3)
            a[axis], b[axis] = -L / 2, L / 2
            off = (axis + 1) % 3
            a[off] = b[off] = sign * s
            ends.append((a, b))
    lift = np.array([0.0, 0.0, 0.5])
    points, body = {}, []
    for k, (a, b) in enumerate(ends):
        lines = bar_body(f"bar{k}", a + lift, b + lift, radius=0.008)
        # an explicit <inertial> (the geom's own mass is then not used)
        lines.insert(
            2,
            f'      <inertial pos="0 0 0" mass="0.2" fullinertia="{_bar_inertia(a, b)}"/>',
        )
        body += lines
        points[f"bar{k}_a"], points[f"bar{k}_b"] = a + lift, b + lift
    names = list(points)
    P = np.array([points[n] for n in names])
    d = np.linalg.norm(P[:, None] - P[None], axis=2)
    cables = []
    shortest = sorted({round(x, 9) for x in d[np.triu_indices(12, 1)]})[0]
    for i, j in itertools.combinations(range(12), 2):
        if i // 4 == j // 4:  # the two bars of one axis: not a cable
            continue
        if abs(d[i, j] - shortest) < 1e-9:
            cables.append((f"c{len(cables)}", names[i], names[j]))
    assert len(cables) == 24, len(cables)
    top = sorted(range(12), key=lambda i: -P[i, 2])[:4]
    world = {}
    for k, i in enumerate(top):
        hook = P[i] * np.array([1.5, 1.5, 1.0]) + np.array([0, 0, 0.25])
        world[f"hook{k}"] = hook
        points[f"hook{k}"] = hook
        cables.append((f"hang{k}", f"hook{k}", names[i]))
    write("icosahedron", body, world, cables, points, 800.0)


def _bar_inertia(a, b):
    L = float(np.linalg.norm(np.asarray(b) - np.asarray(a)))
    u = (np.asarray(b) - np.asarray(a)) / L
    m = 0.2
    I = m * L * L / 12 * (np.eye(3) - np.outer(u, u)) + 1e-5 * np.eye(3)
    return f([I[0, 0], I[1, 1], I[2, 2], I[0, 1], I[0, 2], I[1, 2]])


def column(stages=3):
    """Prisms stacked on a fixed base (a body with no joint); bars of mixed masses."""
    h, r, overlap = 0.25, 0.12, 0.06
    points, body, cables = {}, [], []
    base = [
        '    <body name="base" pos="0 0 0">',
        '      <geom type="cylinder" size="0.3 0.01" pos="0 0 -0.05" mass="5"/>',
    ]
    prev_top = None
    for st in range(stages):
        z0 = st * (h - overlap)
        phase = st * math.radians(60)
        bottom, top = prism_points(r, z0, h, math.radians(150), phase)
        for i in range(3):
            n = f"s{st}b{i}"
            body += bar_body(n, bottom[i], top[i], mass=0.05 + 0.02 * i)
            points[f"{n}_a"], points[f"{n}_b"] = bottom[i], top[i]
        for i in range(3):
            j = (i + 1) % 3
            cables.append((f"s{st}top{i}", f"s{st}b{i}_b", f"s{st}b{j}_b"))
            cables.append((f"s{st}side{i}", f"s{st}b{i}_a", f"s{st}b{j}_b"))
            cables.append((f"s{st}cross{i}", f"s{st}b{j}_a", f"s{st}b{i}_b"))
            cables.append((f"s{st}bottom{i}", f"s{st}b{i}_a", f"s{st}b{j}_a"))
            if st > 0:
                # the lower ends hang in the stage below: tied to its top ends
                cables.append((f"s{st}tie{i}", f"s{st}b{i}_a", f"s{st - 1}b{i}_b"))
                cables.append((f"s{st}tie{i}x", f"s{st}b{i}_a", f"s{st - 1}b{j}_b"))
        prev_top = top
    for i in range(3):
        # the base holds the lowest ends from above and outside (a collar)
        p = points[f"s0b{i}_a"] * np.array([1.8, 1.8, 1.0]) + np.array([0, 0, 0.08])
        base.append(f'      <site name="collar{i}" pos="{f(p)}"/>')
        points[f"collar{i}"] = p
        cables.append((f"collar{i}", f"collar{i}", f"s0b{i}_a"))
        q = points[f"s0b{i}_a"] * np.array([1.8, 1.8, 1.0]) + np.array([0, 0, 0.2])
        q = np.array([q[1], -q[0], q[2]])
        base.append(f'      <site name="stay{i}" pos="{f(q)}"/>')
        points[f"stay{i}"] = q
        cables.append((f"stay{i}", f"stay{i}", f"s0b{i}_a"))
    base.append("    </body>")
    write("column", base + body, {}, cables, points, 1500.0)
    del prev_top


if __name__ == "__main__":
    settle("prism", prism)
    settle("icosahedron", icosahedron)
    settle("column", column)
