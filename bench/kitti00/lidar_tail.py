#!/usr/bin/python3
"""Where the lidar odometry factors of a simulated drive's run disagree, and with what.

    bench/kitti00/lidar_tail.py RUN_DIR DRIVE_DIR

RUN_DIR is the output of `fusemap run` on a simulated drive (graph.g2o, keyframes.tum,
ground_truth.tum, odometry.tum); DRIVE_DIR the simulated drive folder (velodyne_points/ and the
100 Hz ground_truth.txt). Prints, for the lidar factors (consecutive key frames in graph.g2o):
the calibration's gate (99.9 % of chi^2(6) times the median chi^2 over chi^2(6)'s median, as in
the back end, so the covariance scale drops out), how many are outside it, and for the factors
outside and inside the medians of
  - chi^2 of the factor at the final poses, of the measurement against the true relative motion,
    and of the final poses against the truth (the graph's own error),
  - each component of those three errors (mm, deg),
  - speed, turn rate, pitch, roll and road slope of the truth, points per scan, loops nearby,
  - how much the true attitude rate changes within the key frames' sweeps (the part of the
    motion a constant-velocity deskew cannot follow);
then the share outside by speed, turn rate, slope and time, and the lag correlations of the
factors' and the scan-to-scan steps' errors against the truth (negative at lag 1: single key
frames are off; alternating signs: an oscillation), and the roll / pitch rate a constant-velocity
deskew takes for each scan (the last step's) against the sweep's true rate, with its correlation
to the error of the step into that scan. Only the Python standard library.
"""
import bisect
import math
import os
import sys


def qmul(a, b):
    ax, ay, az, aw = a
    bx, by, bz, bw = b
    return (aw * bx + ax * bw + ay * bz - az * by, aw * by - ax * bz + ay * bw + az * bx,
            aw * bz + ax * by - ay * bx + az * bw, aw * bw - ax * bx - ay * by - az * bz)


def qinv(q):
    return (-q[0], -q[1], -q[2], q[3])


def qrot(q, v):
    return qmul(qmul(q, (v[0], v[1], v[2], 0.0)), qinv(q))[:3]


def compose(a, b):
    return (tuple(x + y for x, y in zip(a[0], qrot(a[1], b[0]))), qmul(a[1], b[1]))


def inverse(a):
    qi = qinv(a[1])
    t = qrot(qi, a[0])
    return ((-t[0], -t[1], -t[2]), qi)


def between(a, b):
    return compose(inverse(a), b)


def g2o_error(e):
    """[dp, vec(dq)] with qw >= 0: the units of graph.g2o's information."""
    q = e[1] if e[1][3] >= 0 else tuple(-x for x in e[1])
    return list(e[0]) + list(q[:3])


def rotvec(q):
    q = q if q[3] >= 0 else tuple(-x for x in q)
    n = math.sqrt(q[0] ** 2 + q[1] ** 2 + q[2] ** 2)
    if n < 1e-15:
        return [0.0, 0.0, 0.0]
    a = 2.0 * math.atan2(n, q[3])
    return [a * x / n for x in q[:3]]


def quadratic(r, info):
    return sum(r[i] * info[i][j] * r[j] for i in range(6) for j in range(6))


def roll_pitch_deg(q):
    x, y, z, w = q
    roll = math.atan2(2 * (w * x + y * z), 1 - 2 * (x * x + y * y))
    pitch = math.asin(max(-1.0, min(1.0, 2 * (w * y - z * x))))
    return math.degrees(roll), math.degrees(pitch)


def median(xs):
    xs = sorted(xs)
    return xs[len(xs) // 2] if xs else float('nan')


def corr(a, b):
    ma, mb = sum(a) / len(a), sum(b) / len(b)
    sa = math.sqrt(sum((x - ma) ** 2 for x in a))
    sb = math.sqrt(sum((y - mb) ** 2 for y in b))
    return sum((x - ma) * (y - mb) for x, y in zip(a, b)) / (sa * sb)


def chi2_quantile(m, z):
    """Wilson-Hilferty, as the back end's gate."""
    a = 2.0 / (9.0 * m)
    return m * (1.0 - a + z * math.sqrt(a)) ** 3


def read_tum(path):
    out = []
    for line in open(path):
        if line.startswith('#') or not line.strip():
            continue
        v = list(map(float, line.split()))
        out.append((v[0], (tuple(v[1:4]), tuple(v[4:8]))))
    return out


def read_g2o(path):
    vertices, edges = {}, []
    for line in open(path):
        f = line.split()
        if f and f[0] == 'VERTEX_SE3:QUAT':
            v = list(map(float, f[2:9]))
            vertices[int(f[1])] = (tuple(v[:3]), tuple(v[3:]))
        elif f and f[0] == 'EDGE_SE3:QUAT':
            v = list(map(float, f[3:10]))
            upper = list(map(float, f[10:31]))
            info = [[0.0] * 6 for _ in range(6)]
            k = 0
            for a in range(6):
                for b in range(a, 6):
                    info[a][b] = info[b][a] = upper[k]
                    k += 1
            edges.append((int(f[1]), int(f[2]), (tuple(v[:3]), tuple(v[3:])), info))
    return vertices, edges


def read_truth_100hz(path):
    """ground_truth.txt (T_w_b at 100 Hz), keyed by the time in centiseconds."""
    truth = {}
    for line in open(path):
        if line.startswith('#') or not line.strip():
            continue
        v = line.split()
        truth[round(float(v[0]) * 100)] = (tuple(map(float, v[1:4])), tuple(map(float, v[4:8])))
    return truth


def sweep_rate_change_deg(truth, t):
    """Change of the true body rotation rate across the 0.1 s sweep centred at t (deg)."""
    k = round(t * 100)
    s, m, e = truth[k - 5], truth[k], truth[k + 5]
    first, second = rotvec(qmul(qinv(s[1]), m[1])), rotvec(qmul(qinv(m[1]), e[1]))
    return [math.degrees(b - a) for a, b in zip(first, second)]


def scan_points(drive):
    """Point count per scan (KITTI .bin: 16 bytes a point) and the scans' seconds of day."""
    folder = os.path.join(drive, 'velodyne_points')
    names = sorted(os.listdir(os.path.join(folder, 'data')))
    counts = [os.path.getsize(os.path.join(folder, 'data', n)) // 16 for n in names]
    seconds = []
    for line in open(os.path.join(folder, 'timestamps.txt')):
        if line.strip():
            h, m, s = line.split()[1].split(':')
            seconds.append(int(h) * 3600 + int(m) * 60 + float(s))
    return seconds, counts


def factor_rows(run, drive, truth):
    vertices, edges = read_g2o(os.path.join(run, 'graph.g2o'))
    kf = read_tum(os.path.join(run, 'keyframes.tum'))
    ref = read_tum(os.path.join(run, 'ground_truth.tum'))
    if not len(kf) == len(ref) == len(vertices):
        sys.exit(f'{run}: {len(kf)} key frames, {len(ref)} truth poses, {len(vertices)} vertices')
    seconds, counts = scan_points(drive)
    day0 = seconds[0] - (kf[0][0] % 86400.0)  # the scans' clock against the key frames' stamps
    loops = [e for e in edges if e[1] != e[0] + 1]
    near_loop = {k for e in loops for k in e[:2]}
    rate = [sweep_rate_change_deg(truth, t) for t, _ in kf]
    rows = []
    for i, j, z, info in (e for e in edges if e[1] == e[0] + 1):
        t_opt, t_true = between(vertices[i], vertices[j]), between(ref[i][1], ref[j][1])
        r_opt = g2o_error(compose(inverse(z), t_opt))
        r_true = g2o_error(compose(inverse(z), t_true))
        r_graph = g2o_error(compose(inverse(t_true), t_opt))
        dt = kf[j][0] - kf[i][0]
        pi, pj = ref[i][1][0], ref[j][1][0]
        dist = math.dist(pi, pj)
        scan = bisect.bisect_left(seconds, (kf[j][0] % 86400.0) + day0 - 0.05)
        roll, pitch = roll_pitch_deg(ref[j][1][1])
        rows.append(dict(
            kf=i, t=kf[j][0] - kf[0][0], chi2=quadratic(r_opt, info),
            chi2_true=quadratic(r_true, info), chi2_graph=quadratic(r_graph, info),
            r_opt=r_opt, r_true=r_true, r_graph=r_graph, dt=dt, dist=dist,
            speed=dist / dt, turn=math.degrees(math.sqrt(sum(
                x * x for x in rotvec(t_true[1])))) / dt,
            roll=roll, pitch=pitch,
            slope=math.degrees(math.atan2(pj[2] - pi[2], math.hypot(pj[0] - pi[0],
                                                                    pj[1] - pi[1]))),
            points=counts[min(scan, len(counts) - 1)], loop=(i in near_loop or j in near_loop),
            rate=[abs(b - a) for a, b in zip(rate[i], rate[j])]))
    return rows, len(loops)


def summary(name, rows):
    med = lambda k: median([r[k] for r in rows])
    mabs = lambda k: median([abs(r[k]) for r in rows])
    comp = lambda k, c: median([abs(r[k][c]) for r in rows])
    print(f'{name}: {len(rows)} factors; median chi2 at the final poses {med("chi2"):.1f}, '
          f'measurement vs truth {med("chi2_true"):.1f}, final poses vs truth '
          f'{med("chi2_graph"):.1f}')
    for key, label in (('r_opt', 'at the final poses'), ('r_true', 'measurement vs truth'),
                       ('r_graph', 'final poses vs truth')):
        print(f'  {label:22s} |dx dy dz| ' +
              ' '.join(f'{1000 * comp(key, c):5.1f}' for c in range(3)) + ' mm, |roll pitch yaw| ' +
              ' '.join(f'{2 * math.degrees(comp(key, c)):6.3f}' for c in range(3, 6)) + ' deg')
    print(f'  speed {med("speed"):.2f} m/s, key frames {med("dist"):.2f} m / {med("dt"):.2f} s '
          f'apart, turn {med("turn"):.2f} deg/s, |pitch| {mabs("pitch"):.2f}, |roll| '
          f'{mabs("roll"):.2f}, |slope| {mabs("slope"):.2f} deg, {med("points"):.0f} points, '
          f'{sum(r["loop"] for r in rows) / max(1, len(rows)):.2f} at a loop')
    print('  change of the true roll / pitch / yaw rate across the sweeps: ' +
          ' / '.join(f'{median([r["rate"][c] for r in rows]):.4f}' for c in range(3)) + ' deg')


def shares(rows, key, edges, gate, absolute=False):
    cells = []
    for a, b in zip(edges[:-1], edges[1:]):
        sel = [r for r in rows if a <= (abs(r[key]) if absolute else r[key]) < b]
        cells.append(f'[{a:g}, {b:g}) {sum(r["chi2"] > gate for r in sel)}/{len(sel)}')
    print(f'outside by {key}: ' + ', '.join(cells))


def scan_steps(run, truth):
    """Errors of the lidar odometry's scan-to-scan steps against the truth."""
    odo = read_tum(os.path.join(run, 'odometry.tum'))
    errors = []
    for (ta, a), (tb, b) in zip(odo[:-1], odo[1:]):
        ka, kb = round(ta * 100), round(tb * 100)
        if ka in truth and kb in truth:
            errors.append(g2o_error(compose(inverse(between(a, b)),
                                            between(truth[ka], truth[kb]))))
    print(f'scan-to-scan steps of the lidar odometry against the truth ({len(errors)} steps):')
    for c, label, unit in ((2, 'dz', 1000.0), (3, 'roll', 360.0 / math.pi),
                           (4, 'pitch', 360.0 / math.pi)):
        a = [e[c] for e in errors]
        s = sorted(abs(x) * unit for x in a)
        lags = ', '.join(f'{corr(a[:-k], a[k:]):.2f}' for k in (1, 2, 3))
        print(f'  {label:5s} median |.| {s[len(s) // 2]:.4f}, 95 % {s[int(0.95 * len(s))]:.4f} '
              f'({"mm" if c == 2 else "deg"}); lag 1, 2, 3 correlation {lags}')
    # The rate a constant-velocity deskew takes for scan k (the step into scan k - 1) against the
    # true rate across scan k's sweep, and the step error into scan k.
    rate_error, step_error = [], []
    for k in range(2, len(odo)):
        (t0, a0), (t1, a1), (t2, a2) = odo[k - 2], odo[k - 1], odo[k]
        k1, k2 = round(t1 * 100), round(t2 * 100)
        if not all(x in truth for x in (k1, k2, k2 - 5, k2 + 5)):
            continue
        used = rotvec(between(a0, a1)[1])
        true_rate = rotvec(qmul(qinv(truth[k2 - 5][1]), truth[k2 + 5][1]))
        rate_error.append([used[c] / (t1 - t0) - true_rate[c] / 0.1 for c in range(3)])
        step_error.append(g2o_error(compose(inverse(between(a1, a2)),
                                            between(truth[k1], truth[k2]))))
    for c, label in ((0, 'roll'), (1, 'pitch')):
        a = [x[c] for x in rate_error]
        print(f'  constant-velocity deskew {label} rate error (last step against the sweep): '
              f'median |.| {math.degrees(median([abs(x) for x in a])):.2f} deg/s, correlation '
              f'with the step error into the scan {corr(a, [x[3 + c] for x in step_error]):.2f}')


def main():
    if len(sys.argv) != 3:
        sys.exit(__doc__)
    run, drive = sys.argv[1], sys.argv[2]
    truth = read_truth_100hz(os.path.join(drive, 'ground_truth.txt'))
    rows, n_loops = factor_rows(run, drive, truth)
    spread = median([r['chi2'] / chi2_quantile(6, 0.0) for r in rows])
    gate = spread * chi2_quantile(6, 3.09)
    outside = [r for r in rows if r['chi2'] > gate]
    inside = [r for r in rows if r['chi2'] <= gate]
    total = sum(r['chi2'] for r in rows)
    print(f'{len(rows)} lidar factors, {n_loops} loops; gate chi2 {gate:.1f}: {len(outside)} '
          f'outside, {100 * sum(r["chi2"] for r in outside) / total:.1f} % of the lidar chi2; '
          f'{sum(r["chi2_true"] > gate for r in outside)} of them outside against the truth too '
          f'({sum(r["chi2_true"] > gate for r in inside)} of those inside)')
    summary('outside the gate', outside)
    summary('inside the gate', inside)
    shares(rows, 'speed', [0, 4, 6, 8, 10, 12, 20], gate)
    shares(rows, 'turn', [0, 1, 2, 5, 10, 90], gate)
    shares(rows, 'slope', [0, 0.5, 1, 2, 3, 10], gate, absolute=True)
    shares(rows, 't', list(range(0, 550, 50)), gate)
    adjacent = sum(1 for a, b in zip(rows[:-1], rows[1:]) if a['chi2'] > gate < b['chi2'])
    print(f'adjacent pairs outside: {adjacent} (independent: '
          f'{len(outside) ** 2 / len(rows):.0f})')
    for c, label in ((2, 'dz'), (3, 'roll'), (4, 'pitch')):
        a = [r['r_true'][c] for r in rows]
        print(f'factor error vs truth, {label}: lag 1, 2 correlation {corr(a[:-1], a[1:]):.2f}, '
              f'{corr(a[:-2], a[2:]):.2f}')
    scan_steps(run, truth)


if __name__ == '__main__':
    main()
