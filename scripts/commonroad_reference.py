#!/usr/bin/env python3
"""Independent reference for `ndrisk import commonroad` + `extract`: lead gap, relative speed, THW and TTC of
every ego time step, computed straight from a CommonRoad XML file with numpy (none of ndrisk's code).

    python3 scripts/commonroad_reference.py SCENARIO.xml [...] > reference.csv

Method (docs/import.md, "CommonRoad"), deliberately computed differently from the Rust importer where it can be:
- the ego's lanelet = the lanelet polygon (left bound + reversed right bound) holding the ego's centre, kept
  while it still does; its lane = the lanelet chained with its single predecessors and successors; the centre
  line = midpoints of the matched bound points;
- every vehicle's centre is projected on the ego lane's centre line (nearest point of the nearest segment) and
  its rectangle's half extent along the lane is L/2|cos psi| + W/2|sin psi| with psi = orientation minus the
  heading of that *segment* (the Rust importer interpolates the heading between the vertex tangents); the gap is
  the lead's station minus its half extent minus the ego's station and half extent. A second gap, `gap_corners`,
  projects the rectangles' four corners instead (smallest station of the lead's corners minus the largest of the
  ego's): on the NGSIM maps, whose lane polylines have kinks of a few degrees, the two differ by up to ~0.1 m,
  the geometric uncertainty of "bumper to bumper along the lane" on such a map;
- lead = the vehicle with a positive gap whose centre lies strictly between the ego lane's bounds (offsets
  at the ego), nearest first;
- relative speed = v_lead cos(psi_lead) - v_ego cos(psi_ego) (psi: heading minus the lane's heading at the
  centre's foot point), THW = gap / v_ego, TTC = gap / (-relative speed) when closing, else inf.

Output columns: trip,t,lead,gap,vrel,thw,ttc,gap_corners (trip = <benchmarkID>/<ego id>; egos: car/truck/bus/motorcycle
with >= 5 s of states).

    python3 scripts/commonroad_reference.py --crossings SCENARIO.xml [...] > crossings.csv

lists instead every moment a vehicle's near edge (its rectangle corner nearest the ego lane, from the projected
corners) reaches the ego lane's left or right line from outside, interpolated linearly between time steps, while
its gap is in (0, 60] m: columns trip,target,side,t_cross,lane_change,target_lane_change,ego_keeps_lane;
lane_change = 1 when the vehicle's centre then enters the ego lane within 10.3 s and stays inside for at least 1 s
(the cut-in definition of docs/events.md §5), 0 for an edge that only touches the line. The last two come from
the scenario's own lanelet assignment (lanelet polygons holding the centres, not the projections):
target_lane_change = 1 when the vehicle's centre is in a lanelet outside the ego's lane (the ego's lanelet
chain at that step) at some step of the 3 s before the crossing and in the ego's lane at some step 0.5–11.3 s
after it; ego_keeps_lane = 1 when the ego's lanelet chain is
the same at every step from the crossing to the step when the vehicle's centre has been inside for 1 s (or
11.3 s after the crossing).
"""

import sys
import xml.etree.ElementTree as ET

import numpy as np


# `[events] cut_in_enter_within_s` (docs/events.md §5: mean + 2 SD of naturalistic lane-change durations).
ENTER_WITHIN_S = 10.3


def points(el):
    return np.array([[float(p.find("x").text), float(p.find("y").text)] for p in el.findall("point")])


def read(path):
    root = ET.parse(path).getroot()
    dt = float(root.get("timeStepSize"))
    lanelets = {}
    for ll in root.findall("lanelet"):
        lid = int(ll.get("id"))
        left, right = points(ll.find("leftBound")), points(ll.find("rightBound"))
        lanelets[lid] = {
            "left": left,
            "right": right,
            "pred": [int(e.get("ref")) for e in ll.findall("predecessor")],
            "succ": [int(e.get("ref")) for e in ll.findall("successor")],
        }
    obstacles = {}
    for ob in root.findall("dynamicObstacle"):
        rect = ob.find("shape/rectangle")
        states = {}
        for st in [ob.find("initialState")] + ob.findall("trajectory/state"):
            try:
                states[int(st.find("time/exact").text)] = (
                    float(st.find("position/point/x").text),
                    float(st.find("position/point/y").text),
                    float(st.find("orientation/exact").text),
                    float(st.find("velocity/exact").text),
                )
            except (AttributeError, TypeError):
                pass
        obstacles[int(ob.get("id"))] = {
            "type": ob.find("type").text,
            "length": float(rect.find("length").text),
            "width": float(rect.find("width").text),
            "states": states,
        }
    return root.get("benchmarkID"), dt, lanelets, obstacles


def inside(poly, p):
    x, y = poly[:, 0], poly[:, 1]
    xj, yj = np.roll(x, 1), np.roll(y, 1)
    crosses = (y > p[1]) != (yj > p[1])
    with np.errstate(divide="ignore", invalid="ignore"):
        xint = (xj - x) * (p[1] - y) / (yj - y) + x
    return bool(np.count_nonzero(crosses & (p[0] < xint)) % 2)


def chain(lanelets, lid):
    ids = [lid]
    cur = lid
    while len(lanelets[cur]["pred"]) == 1 and lanelets[cur]["pred"][0] in lanelets and lanelets[cur]["pred"][0] not in ids:
        cur = lanelets[cur]["pred"][0]
        ids.insert(0, cur)
    cur = lid
    while len(lanelets[cur]["succ"]) == 1 and lanelets[cur]["succ"][0] in lanelets and lanelets[cur]["succ"][0] not in ids:
        cur = lanelets[cur]["succ"][0]
        ids.append(cur)
    centre, half = [], []
    chain.ids = tuple(ids)
    for i in ids:
        l, r = lanelets[i]["left"], lanelets[i]["right"]
        c = (l + r) / 2
        h = np.linalg.norm(l - r, axis=1) / 2
        for k in range(len(c)):
            if centre and np.linalg.norm(c[k] - centre[-1]) < 1e-9:
                continue
            centre.append(c[k])
            half.append(h[k])
    return np.array(centre), np.array(half)


def project(line, p):
    """(s, d, heading, segment, u) of the nearest point of polyline `line` to p; None beyond the ends."""
    a, b = line[:-1], line[1:]
    v = b - a
    len2 = np.einsum("ij,ij->i", v, v)
    u = np.einsum("ij,ij->i", p - a, v) / len2
    uc = np.clip(u, 0, 1)
    foot = a + uc[:, None] * v
    d2 = np.einsum("ij,ij->i", p - foot, p - foot)
    i = int(np.argmin(d2))
    if (i == 0 and u[i] < 0) or (i == len(v) - 1 and u[i] > 1):
        return None
    seglen = np.sqrt(len2)
    s = float(np.sum(seglen[:i]) + uc[i] * seglen[i])
    t = v[i] / seglen[i]
    n = np.array([-t[1], t[0]])
    return s, float(np.dot(p - foot[i], n)), float(np.arctan2(t[1], t[0])), i, float(uc[i])


def half_long(length, width, psi):
    return length / 2 * abs(np.cos(psi)) + width / 2 * abs(np.sin(psi))


def corners(x, y, th, length, width):
    c, s = np.cos(th), np.sin(th)
    out = []
    for a, b in ((1, 1), (1, -1), (-1, 1), (-1, -1)):
        out.append([x + a * length / 2 * c - b * width / 2 * s, y + a * length / 2 * s + b * width / 2 * c])
    return np.array(out)


def main(paths, crossings=False):
    print("trip,target,side,t_cross,lane_change,target_lane_change,ego_keeps_lane" if crossings else "trip,t,lead,gap,vrel,thw,ttc,gap_corners")
    for path in paths:
        bench, dt, lanelets, obstacles = read(path)
        polys = {i: np.vstack([l["left"], l["right"][::-1]]) for i, l in lanelets.items()}
        for eid, ego in sorted(obstacles.items()):
            steps = sorted(ego["states"])
            if ego["type"] not in ("car", "truck", "bus", "motorcycle") or (steps[-1] - steps[0]) * dt < 5 - 1e-9:
                continue
            prev = None
            ego_chain = {}  # step -> the ego's lanelet chain (ids)
            hist = {}  # target -> [(t, penetration left, penetration right, gap, lane, centre inside)]
            for k in steps:
                x, y, th, v = ego["states"][k]
                if prev is not None and inside(polys[prev], (x, y)):
                    lid = prev
                else:
                    cands = [i for i in sorted(polys) if inside(polys[i], (x, y))]
                    if not cands:
                        prev = None
                        continue
                    lid = min(cands, key=lambda i: (abs(project(chain(lanelets, i)[0], np.array([x, y]))[1]), i))
                prev = lid
                line, half = chain(lanelets, lid)
                lane_ids = chain.ids
                ego_chain[k] = lane_ids
                pe = project(line, np.array([x, y]))
                if pe is None:
                    continue
                hw = half[pe[3]] + pe[4] * (half[pe[3] + 1] - half[pe[3]])
                left, right = hw - pe[1], -hw - pe[1]
                ego_half = half_long(ego["length"], ego["width"], th - pe[2])
                ego_front = max(project(line, c)[0] for c in corners(x, y, th, ego["length"], ego["width"]) if project(line, c))
                best = None
                for oid, ob in obstacles.items():
                    if oid == eid or k not in ob["states"]:
                        continue
                    ox, oy, oth, ov = ob["states"][k]
                    po = project(line, np.array([ox, oy]))
                    cs = [project(line, c) for c in corners(ox, oy, oth, ob["length"], ob["width"])]
                    if po is None or any(c is None for c in cs):
                        continue
                    gap_corners = min(c[0] for c in cs) - ego_front
                    if crossings:
                        p_left = left - min(c[1] - pe[1] for c in cs)
                        p_right = max(c[1] - pe[1] for c in cs) - right
                        centre_in = right < po[1] - pe[1] < left
                        hist.setdefault(oid, []).append((k * dt, p_left, p_right, gap_corners, lane_ids, centre_in))
                        continue
                    if not (right < po[1] - pe[1] < left):
                        continue
                    gap = (po[0] - half_long(ob["length"], ob["width"], oth - po[2])) - (pe[0] + ego_half)
                    if gap <= 0 or po[0] - pe[0] > 150:
                        continue
                    vrel = ov * np.cos(oth - po[2]) - v * np.cos(th - pe[2])
                    if best is None or gap < best[1] or (gap == best[1] and oid < best[0]):
                        best = (oid, gap, vrel, gap_corners)
                if crossings or best is None:
                    continue
                oid, gap, vrel, gap_corners = best
                thw = gap / v if v > 0 else float("inf")
                ttc = gap / -vrel if vrel < 0 else float("inf")
                print(f"{bench}/{eid},{k * dt:.10g},{oid},{gap:.6f},{vrel:.6f},{thw:.6f},{ttc:.6f},{gap_corners:.6f}")
            for oid, h in sorted(hist.items()):
                for n in range(1, len(h)):
                    before, now = h[n - 1], h[n]
                    if before[4] != now[4] or now[0] - before[0] > 1.5 * dt:
                        continue
                    for side, j in (("left", 1), ("right", 2)):
                        if not (before[j] < 0 <= now[j]) or not 0 < now[3] <= 60:
                            continue
                        tc = before[0] + (now[0] - before[0]) * (-before[j]) / (now[j] - before[j])
                        lc = enters(h, n, tc, dt)
                        tlc = target_changes(polys, obstacles[oid], ego_chain, tc, dt)
                        keeps = ego_keeps(ego_chain, h, n, tc, dt)
                        print(f"{bench}/{eid},{oid},{side},{tc:.6f},{int(lc)},{int(tlc)},{int(keeps)}")


def lanelets_at(polys, ob, k):
    """The lanelets whose polygon holds the vehicle's centre at step k (empty without a state)."""
    if k not in ob["states"]:
        return set()
    x, y = ob["states"][k][:2]
    return {i for i in polys if inside(polys[i], (x, y))}


def target_changes(polys, ob, ego_chain, tc, dt):
    """Is the vehicle's centre in a lanelet outside the ego's lane at some step of the 3 s before the crossing,
    and in the ego's lane at some step 0.5-4 s after it (lanelet polygons, the ego's chain at that step)?"""
    def where(k):
        if k not in ego_chain:
            return None
        ids = lanelets_at(polys, ob, k)
        return None if not ids else bool(ids & set(ego_chain[k]))

    kc = int(round(tc / dt))
    before = [where(k) for k in range(kc - int(round(3 / dt)), kc + 1)]
    after = [where(k) for k in range(kc + int(round(0.5 / dt)), kc + int(round((ENTER_WITHIN_S + 1) / dt)) + 1)]
    return any(w is False for w in before) and any(w is True for w in after)


def ego_keeps(ego_chain, h, n, tc, dt):
    """Is the ego's lanelet chain one and the same from the crossing to 1 s after the entry (docs/events.md §5)?"""
    t_end = tc + ENTER_WITHIN_S + 1
    start = None
    for m in range(n, len(h)):
        if h[m][5]:
            start = h[m][0] if start is None else start
            if h[m][0] - start >= 1 - 1e-9:
                t_end = h[m][0]
                break
    ks = [k for k in ego_chain if tc - 1e-9 <= k * dt <= t_end + 1e-9]
    return len({ego_chain[k] for k in ks}) == 1


def enters(h, n, tc, dt):
    """Does the centre enter the lane within ENTER_WITHIN_S of tc (same lane frame, consecutive steps), >= 1 s?"""
    start = None
    for m in range(n, len(h)):
        if h[m][4] != h[n][4] or (m > n and h[m][0] - h[m - 1][0] > 1.5 * dt):
            return False
        if h[m][5]:
            if start is None:
                if h[m][0] - tc > ENTER_WITHIN_S:
                    return False
                start = h[m][0]
            if h[m][0] - start >= 1 - 1e-9:
                return True
        elif start is not None:
            return False
    return False


if __name__ == "__main__":
    args = sys.argv[1:]
    main([a for a in args if a != "--crossings"], "--crossings" in args)
