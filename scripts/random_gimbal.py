#!/usr/bin/env python3
"""A random 3-axis camera gimbal as a URDF, for sweeps against models the shipped scenarios do not
use (docs/performance.md, "Random models"). Deterministic in its seed.

  scripts/random_gimbal.py SEED OUT.urdf      prints a one-line description of the model

What varies: the topology (yaw-roll-pitch twice as often as yaw-pitch-roll), each axis's sign, a
misalignment of each axis of up to 2 deg, the joint frames (turned by quarter turns or at random,
the axes re-expressed in them), masses 0.3x to 3x and lengths 0.6x to 1.6x those of
sim/models/gimbal_yrp.urdf, centres of mass up to 12 mm off the axes, inertia tensors rotated
at random, joint limits (a continuous yaw seven times in ten, else +-3 rad), efforts scaled with
the arm, and the camera frame (the base's axes, the optical convention or a small random turn).
"""
import math
import random
import sys


def matmul(a, b):
    return [[sum(a[i][k] * b[k][j] for k in range(3)) for j in range(3)] for i in range(3)]


def transpose(a):
    return [[a[j][i] for j in range(3)] for i in range(3)]


def apply(a, v):
    return [sum(a[i][k] * v[k] for k in range(3)) for i in range(3)]


def rpy_to_r(r, p, y):
    cr, sr, cp, sp, cy, sy = math.cos(r), math.sin(r), math.cos(p), math.sin(p), math.cos(y), math.sin(y)
    rx = [[1, 0, 0], [0, cr, -sr], [0, sr, cr]]
    ry = [[cp, 0, sp], [0, 1, 0], [-sp, 0, cp]]
    rz = [[cy, -sy, 0], [sy, cy, 0], [0, 0, 1]]
    return matmul(rz, matmul(ry, rx))


def r_to_rpy(m):
    p = math.asin(max(-1.0, min(1.0, -m[2][0])))
    return math.atan2(m[2][1], m[2][2]), p, math.atan2(m[1][0], m[0][0])


def axis_angle(a, t):
    n = math.sqrt(sum(x * x for x in a))
    a = [x / n for x in a]
    k = [[0, -a[2], a[1]], [a[2], 0, -a[0]], [-a[1], a[0], 0]]
    k2 = matmul(k, k)
    return [[(1 if i == j else 0) + math.sin(t) * k[i][j] + (1 - math.cos(t)) * k2[i][j] for j in range(3)]
            for i in range(3)]


def main():
    seed, out = int(sys.argv[1]), sys.argv[2]
    rnd = random.Random(seed)

    def rand_rot(max_angle):
        return axis_angle([rnd.gauss(0, 1) for _ in range(3)], rnd.uniform(0, max_angle))

    eye = [[1, 0, 0], [0, 1, 0], [0, 0, 1]]
    topo = rnd.choice(['yrp', 'yrp', 'ypr'])
    ms = math.exp(rnd.uniform(math.log(0.3), math.log(3)))
    ls = math.exp(rnd.uniform(math.log(0.6), math.log(1.6)))
    axes = {'yrp': 'zxy', 'ypr': 'zyx'}[topo]
    unit = {'x': [1, 0, 0], 'y': [0, 1, 0], 'z': [0, 0, 1]}
    offsets = ([[0, 0, -0.022], [-0.045, 0, -0.055], [0.048, 0.042, -0.012]] if topo == 'yrp' else
               [[0, 0, -0.022], [-0.01, 0.045, -0.05], [0.05, -0.045, -0.01]])
    masses = [m * ms for m in (0.30, 0.12, 0.10, 0.05, 0.25)]
    lines = ['<?xml version="1.0"?>', '<robot name="random_gimbal_%d">' % seed]

    def link(name, m):
        pr = sorted(rnd.uniform(0.5, 1.5) * m * (0.03 * ls) ** 2 for _ in range(3))
        pr[2] = min(pr[2], 0.95 * (pr[0] + pr[1]))  # the triangle inequality
        q = rand_rot(0.3)
        inertia = matmul(q, matmul([[pr[0], 0, 0], [0, pr[1], 0], [0, 0, pr[2]]], transpose(q)))
        c = [rnd.uniform(-0.012, 0.012) * ls for _ in range(3)]
        lines.append(
            '  <link name="%s"><inertial><origin xyz="%.5f %.5f %.5f" rpy="0 0 0"/><mass value="%.5f"/>'
            '<inertia ixx="%.6e" ixy="%.6e" ixz="%.6e" iyy="%.6e" iyz="%.6e" izz="%.6e"/></inertial></link>' %
            (name, c[0], c[1], c[2], m, inertia[0][0], inertia[0][1], inertia[0][2], inertia[1][1], inertia[1][2],
             inertia[2][2]))

    link('base_link', masses[0])
    continuous = rnd.random() < 0.7
    desc = [topo, 'mass x%.2f' % ms, 'length x%.2f' % ls]
    frame = eye  # the current link frame in the base's axes, at zero joint angles
    for i in range(3):
        k = rnd.random()
        if k < 0.4:
            turn = eye
        elif k < 0.8:
            turn = rpy_to_r(*(rnd.choice([0, math.pi / 2, -math.pi / 2, math.pi]) for _ in range(3)))
        else:
            turn = rand_rot(math.pi)
        child = matmul(frame, turn)
        physical = apply(rand_rot(math.radians(2.0)), unit[axes[i]])
        sign = rnd.choice([1, -1])
        axis = [sign * x for x in apply(transpose(child), physical)]
        origin = apply(transpose(frame), [x * ls for x in offsets[i]])
        r, p, y = r_to_rpy(turn)
        if i == 0:
            limits = None if continuous else (-3.0, 3.0)
        elif axes[i] == 'x':
            a = rnd.uniform(0.75, 1.2)
            limits = (-a, a)
        else:
            limits = (-rnd.uniform(0.75, 1.4), rnd.uniform(1.75, 2.2))
        if limits and sign < 0:
            limits = (-limits[1], -limits[0])
        effort = max(0.05, (0.8, 0.6, 0.4)[i] * ms * ls * rnd.uniform(0.8, 1.5))
        if limits is None:
            limit = '<limit effort="%.3f" velocity="15.0"/>' % effort
        else:
            limit = '<limit lower="%.4f" upper="%.4f" effort="%.3f" velocity="15.0"/>' % (limits[0], limits[1], effort)
        parent = 'base_link' if i == 0 else 'link%d' % i
        lines.append(
            '  <joint name="joint%d" type="%s"><parent link="%s"/><child link="link%d"/>'
            '<origin xyz="%.5f %.5f %.5f" rpy="%.6f %.6f %.6f"/><axis xyz="%.6f %.6f %.6f"/>%s'
            '<dynamics damping="%.4f" friction="%.4f"/></joint>' %
            (i + 1, 'continuous' if limits is None else 'revolute', parent, i + 1, origin[0], origin[1], origin[2], r,
             p, y, axis[0], axis[1], axis[2], limit, 0.002 * ms, 0.004 * ms))
        link('link%d' % (i + 1), masses[i + 1])
        frame = child
        desc.append('%s%s%s' % ('-' if sign < 0 else '+', axes[i], ' (turned frame)' if turn != eye else ''))
    k = rnd.random()
    camera = eye if k < 0.5 else (rpy_to_r(-math.pi / 2, 0, -math.pi / 2) if k < 0.8 else rand_rot(0.2))
    r, p, y = r_to_rpy(matmul(transpose(frame), camera))
    o = apply(transpose(frame), [0.0, -0.01 * ls, -0.005 * ls])
    lines.append('  <joint name="camera_joint" type="fixed"><parent link="link3"/><child link="camera_link"/>'
                 '<origin xyz="%.5f %.5f %.5f" rpy="%.6f %.6f %.6f"/></joint>' % (o[0], o[1], o[2], r, p, y))
    link('camera_link', masses[4])
    desc.append('camera frame ' + ('as the base' if k < 0.5 else ('optical' if k < 0.8 else 'turned')))
    lines.append('</robot>')
    with open(out, 'w') as f:
        f.write('\n'.join(lines) + '\n')
    print(', '.join(desc))


if __name__ == '__main__':
    main()
