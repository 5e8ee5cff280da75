"""What each robot believes about n and theta, updated in compiled code at the start of every step.

The kernel (:mod:`colony_abm.core.clock.advance`) calls :func:`update` at the
start of each step, after the step's uniform draws and before the idle
robots decide; every mechanism then decides from the robot's belief
(``rows[N]``, ``rows[THETA]``), not from the truth. The rules
(docs/information.md):

- **delayed**: the truth at the start of step s (n active, theta) is sent
  to every robot and arrives at step s + D (D = the latency in steps); each
  robot misses each message with probability ``loss``, one uniform from the
  run's generator per robot present and message (none when ``loss`` is 0),
  and keeps the last value it received. D = 0 and no loss is the broadcast.
- **local**: a communication graph over the robots present (a disc of
  ``radius``, each robot's k nearest, or given edges). n is estimated by
  *count*: the active robots in a robot's closed neighbourhood times the
  robots present over the neighbourhood's size (exact on a complete graph);
  or by *gossip*: each robot's share of active robots x_i becomes
  (1 - mix) (mean of x over its closed neighbourhood) + mix a_i, and n = x_i
  times the robots present. theta is read from the nest's beacon by the
  robots within its range (*beacon*), or only at a delivery, then passed on
  hop by hop as the freshest reading a neighbour holds (*carried*).

Links are the graph's directed adjacency in CSR form (``heads``, ``links``):
robot i hears ``links[heads[i]:heads[i + 1]]``; a disc or given graph lists
each edge both ways. The disc graph comes from a scan of all pairs
(ascending) up to BRUTE_LIMIT robots, and beyond from the spatial grid
(:mod:`colony_abm.core.motion.spatial`): the same links, in the grid's order (a
crowded nest puts hundreds of candidates around a robot, and sorting them
cost more than the rest of the step). Only gossip's sums depend on the
order, and a swarm's size fixes which path it takes. After every update the settings array holds
the step's statistics: the mean and standard deviation of the beliefs'
errors against the truth, the graph's components and mean degree.
"""

from __future__ import annotations

import math

import numpy as np
from numba import njit

from colony_abm.core.motion import spatial
from colony_abm.core.world import draws
from colony_abm.core.world.switching import State

BROADCAST, DELAYED, LOCAL = 0, 1, 2
DISC, NEAREST, GIVEN = 0, 1, 2
COUNT, GOSSIP = 0, 1
BEACON, CARRIED = 0, 1
IDLE, FORAGE, RETURN, REMOVED = int(State.IDLE), int(State.FORAGE), int(State.RETURN), int(State.REMOVED)

# the settings (and state, and statistics) array
(MODEL, DELAY, LOSS, GRAPH, RADIUS, K, ESTIMATE, MIX, THETA_SOURCE, BEACON_RANGE, COMPLETE, DT, LOST,
 LOST_CAPACITY, ERR_N, SD_N, ERR_THETA, SD_THETA, COMPONENTS, DEGREE) = range(20)
SETTINGS = 20
STATISTICS = (ERR_N, SD_N, ERR_THETA, SD_THETA, COMPONENTS, DEGREE)
# the rows of the beliefs array: belief n, belief theta, the time theta was read, the gossip share, scratch
N, THETA, STAMP, SHARE, SCRATCH, SCRATCH_2 = range(6)
ROWS = 6
BRUTE_LIMIT = 64  # swarms up to this size scan all pairs for the disc graph (cheaper than a grid)


@njit(cache=True)
def update(s, t, z, status, active, theta, present, bset, rows, history, given, scratch, lost, bits):
    """Step s's beliefs (at time t) from the truth (``active``, ``theta``, ``present`` robots); then its statistics."""
    model = int(bset[MODEL])
    if model == DELAYED:
        _delayed(s, status, active, theta, bset, rows, history, lost, bits)
        errors(status, active, theta, bset, rows)
    elif model == LOCAL and int(bset[GRAPH]) == DISC and bset[COMPLETE] <= 0.0 and z.size > BRUTE_LIMIT:
        disc_step(t, z, status, theta, present, bset, rows, scratch)
        errors(status, active, theta, bset, rows)
    elif model == LOCAL:
        complete = bset[COMPLETE] > 0.0
        heads, links = graph(z, status, bset, given, scratch)
        _estimate_n(status, present, heads, links, complete, bset, rows)
        _read_theta(t, z, status, theta, heads, links, complete, bset, rows)
        errors(status, active, theta, bset, rows)
        connectivity(status, present, heads, links, complete, bset)


@njit(cache=True)
def _delayed(s, status, active, theta, bset, rows, history, lost, bits):
    """Send step s's truth; deliver step s - D's message to each robot present (each may miss it)."""
    delay = int(bset[DELAY])
    slot = s % (delay + 1)
    history[slot, 0], history[slot, 1] = active, theta
    if s - delay < 1:
        return  # nothing sent yet has arrived: the robots keep what they knew at t = 0
    arriving = (s - delay) % (delay + 1)
    value_n, value_theta = history[arriving, 0], history[arriving, 1]
    loss = bset[LOSS]
    count = int(bset[LOST])
    for i in range(status.size):
        if status[i] == REMOVED:
            continue
        if loss > 0.0 and draws.uniform(bits) < loss:
            lost[count, 0], lost[count, 1] = s, i
            count += 1
            continue
        rows[N, i], rows[THETA, i] = value_n, value_theta
    bset[LOST] = count


@njit(cache=True)
def room_for(bset, n):
    """Whether the lost-message buffer has room for one more step's losses of ``n`` robots."""
    return bset[MODEL] != DELAYED or bset[LOSS] <= 0.0 or bset[LOST] + n <= bset[LOST_CAPACITY]


@njit(cache=True)
def graph(z, status, bset, given, scratch):
    """The step's links (heads, links) among the robots present; empty for a complete graph (never listed).

    ``scratch`` (int64, at least n + 1) holds the heads, then as many links as fit (and, beyond
    BRUTE_LIMIT robots, the pairs they come from); a graph with more is listed into arrays of its own.
    """
    n = z.size
    kind = int(bset[GRAPH])
    if bset[COMPLETE] > 0.0:
        return scratch[: n + 1] * 0, scratch[:0]
    if kind == DISC:
        return disc_into(z, status, bset[RADIUS], scratch[: n + 1], scratch[n + 1:])
    if kind == NEAREST:
        return nearest(z, status, int(bset[K]))
    return _present_links(given[: n + 1], given[n + 1:], status)


def scratch_size(n: int) -> int:
    """The scratch a swarm of n robots needs: heads, then every link for small swarms; beyond, room for 16
    links a robot and as many for the pairs they come from; at least the 4 n counts of :func:`disc_step`."""
    return max(4 * n, n + 1 + (n * (n - 1) if n <= BRUTE_LIMIT else 32 * n))


@njit(cache=True)
def disc(z, status, radius):
    """Each robot present hears every other within ``radius`` (ascending); a grid beyond BRUTE_LIMIT robots."""
    n = z.size
    return disc_into(z, status, radius, np.zeros(n + 1, dtype=np.int64), np.empty(32 * n, dtype=np.int64))


@njit(cache=True)
def disc_into(z, status, radius, heads, room):
    """:func:`disc` into ``heads`` and ``room`` (or, when they do not fit, arrays of their own)."""
    n = z.size
    if n <= BRUTE_LIMIT:
        used = _scan(z, status, radius, heads, room)
        if used <= room.size:
            return heads, room[:used]
        links = np.empty(used, dtype=np.int64)
        _scan(z, status, radius, heads, links)
        return heads, links
    half = room.size // 2
    pairs = _grid_pairs(z, status, radius, room[half:])
    if 2 * pairs > room[half:].size:  # more pairs than room: list them again into an array of their own
        listed = np.empty(2 * pairs, dtype=np.int64)
        _grid_pairs(z, status, radius, listed)
    else:
        listed = room[half:]
    links = room[: 2 * pairs] if 2 * pairs <= half else np.empty(2 * pairs, dtype=np.int64)
    _from_pairs(listed, pairs, heads, links)
    return heads, links


@njit(cache=True)
def _scan(z, status, radius, heads, out):
    """Every pair's test, ascending: the links into ``out`` as far as they fit; return how many there are."""
    n = z.size
    reach = radius * radius
    used = 0
    heads[0] = 0
    for i in range(n):
        if status[i] != REMOVED:
            x, y = z[i].real, z[i].imag
            for j in range(n):
                dx, dy = z[j].real - x, z[j].imag - y
                if j != i and status[j] != REMOVED and dx * dx + dy * dy <= reach:
                    if used < out.size:
                        out[used] = j
                    used += 1
        heads[i + 1] = used
    return used


@njit(cache=True)
def _grid_pairs(z, status, radius, out):
    """The pairs (i, j > i) within ``radius``, found through the grid, into ``out`` (i, j, i, j, ...) as far as
    they fit; return how many pairs there are. Each pair is tested once."""
    n = z.size
    reach = radius * radius
    include = status != REMOVED
    grid = spatial.build(z, include, radius)
    inv = grid[4]
    near = np.empty(n, dtype=np.int64)
    pairs = 0
    for i in range(n):
        if include[i]:
            x, y = z[i].real, z[i].imag
            count = spatial.block(grid, math.floor(x * inv), math.floor(y * inv), 1, i, near)
            for m in range(count):
                j = near[m]
                dx, dy = z[j].real - x, z[j].imag - y
                if dx * dx + dy * dy <= reach:
                    if 2 * pairs + 1 < out.size:
                        out[2 * pairs], out[2 * pairs + 1] = i, j
                    pairs += 1
    return pairs


@njit(cache=True)
def _from_pairs(listed, pairs, heads, links):
    """The CSR links of undirected pairs: each robot hears its partners, in the pairs' order."""
    n = heads.size - 1
    heads[:] = 0
    for p in range(pairs):
        heads[listed[2 * p] + 1] += 1
        heads[listed[2 * p + 1] + 1] += 1
    for i in range(n):
        heads[i + 1] += heads[i]
    fill = heads[:n].copy()
    for p in range(pairs):
        a, b = listed[2 * p], listed[2 * p + 1]
        links[fill[a]] = b
        fill[a] += 1
        links[fill[b]] = a
        fill[b] += 1


@njit(cache=True)
def disc_step(t, z, status, theta, present, bset, rows, scratch):
    """A disc graph's whole update in one visit of its pairs, without listing its links.

    Each pair within the radius adds to both robots' counts (heard, active
    heard), gossip sums and freshest carried reading, and joins their
    components; the estimates then follow as on listed links (the same
    values; gossip's sums in another order: tested). A crowded nest of 10,000
    robots has some 600,000 links: listing them, then reading them back, cost
    twice a visit. Counting visits the pairs cell by cell (:func:`visit_cells`);
    gossip, whose sums depend on their order, visits them robot by robot
    (:func:`visit_robots`), the order its values were first defined in. Swarms
    of at most BRUTE_LIMIT robots list their links instead (cheaper there).
    ``scratch`` (int64, at least 4 n) holds the counts.
    """
    if int(bset[ESTIMATE]) == GOSSIP or not visit_cells(t, z, status, theta, present, bset, rows, scratch):
        visit_robots(t, z, status, theta, present, bset, rows, scratch)


@njit(cache=True)
def visit_robots(t, z, status, theta, present, bset, rows, scratch):
    """:func:`disc_step` robot by robot in index order, each pair (i, j > i) found in the hashed grid around i."""
    n = z.size
    reach = bset[RADIUS] * bset[RADIUS]
    gossip, carried = int(bset[ESTIMATE]) == GOSSIP, int(bset[THETA_SOURCE]) == CARRIED
    share, stamp = rows[SHARE], rows[STAMP]
    heard, active_heard, best, parent = scratch[:n], scratch[n: 2 * n], scratch[2 * n: 3 * n], scratch[3 * n: 4 * n]
    total = rows[SCRATCH]
    for i in range(n):
        total[i], heard[i], active_heard[i], best[i], parent[i] = share[i], 0, 0, i, i
    include = status != REMOVED
    grid = spatial.build(z, include, bset[RADIUS])
    inv = grid[4]
    near = np.empty(n, dtype=np.int64)
    for i in range(n):
        if include[i]:
            x, y = z[i].real, z[i].imag
            count = spatial.block(grid, math.floor(x * inv), math.floor(y * inv), 1, i, near)
            for m in range(count):
                j = near[m]
                dx, dy = z[j].real - x, z[j].imag - y
                if dx * dx + dy * dy <= reach:  # i and j hear each other (written out: a call per pair cost 5 x)
                    heard[i] += 1
                    heard[j] += 1
                    active_heard[i] += int(status[j] == FORAGE or status[j] == RETURN)
                    active_heard[j] += int(status[i] == FORAGE or status[i] == RETURN)
                    if gossip:
                        total[i] += share[j]
                        total[j] += share[i]
                    if carried:
                        _fresher(i, j, stamp, best)
                        _fresher(j, i, stamp, best)
                    a, b = _root(parent, i), _root(parent, j)
                    if a != b:
                        parent[max(a, b)] = min(a, b)
    roots = 0
    for i in range(n):
        roots += int(include[i] and _root(parent, i) == i)
    _settle(t, z, status, theta, present, bset, rows, heard, active_heard, best, roots)


ACTIVE = 1 << 32  # a tally counts the robots heard below this, the active ones heard in its multiples
CELLS_PER_ROBOT = 16  # beyond this many cells a robot (a swarm spread far), counting visits robot by robot


@njit(cache=True)
def visit_cells(t, z, status, theta, present, bset, rows, scratch):
    """:func:`disc_step` without gossip, cell by cell; False (nothing done) if the grid would be too sparse.

    The robots present are sorted by cell of side ``radius`` (a counting sort
    over the dense grid of their bounding box, cells in rows), their
    positions and activity copied in that order, so that a cell's robots,
    and a row's, are contiguous. Each robot is paired with the robots after
    it in its cell and the cell to the east (one run), and with the three
    cells to the north (one run): every pair is tested once, on squared
    distances, and a pair found adds to both robots' tallies. Tallies are
    integers, and the freshest reading and the components do not depend on
    the order pairs are found in, so the values are those of
    :func:`visit_robots`, value for value (tested). Measured on states of
    ``paper@10000``: 2.4 ms a step against visit_robots' 7.3 (docs/information.md).
    """
    n = z.size
    radius = bset[RADIUS]
    cell = radius * (1.0 + 1e-9)  # a hair wider: two robots within radius are never two cells apart
    inv, reach = 1.0 / cell, radius * radius
    low_x, low_y, high_x, high_y, count = math.inf, math.inf, -math.inf, -math.inf, 0
    for i in range(n):
        if status[i] != REMOVED:
            x, y = z[i].real, z[i].imag
            low_x, low_y, high_x, high_y = min(low_x, x), min(low_y, y), max(high_x, x), max(high_y, y)
            count += 1
    if count == 0:
        return False
    if ((high_x - low_x) * inv + 1.0) * ((high_y - low_y) * inv + 1.0) > CELLS_PER_ROBOT * n:
        return False
    wide, tall = int((high_x - low_x) * inv) + 1, int((high_y - low_y) * inv) + 1
    start = np.zeros(wide * tall + 1, dtype=np.int64)
    order, xs, ys, active = _sort_by_cell(z, status, low_x, low_y, inv, wide, start, count)
    tally = np.zeros(count, dtype=np.int64)  # robots heard + (active robots heard) * ACTIVE, in sort order
    parent = np.arange(count)
    carried = int(bset[THETA_SOURCE]) == CARRIED
    stamp = rows[STAMP]
    best = scratch[2 * n: 3 * n]
    for i in range(n):
        best[i] = i
    found = np.empty(count, dtype=np.int64)
    for c in range(wide * tall):
        if start[c] == start[c + 1]:
            continue
        cx, cy = c % wide, c // wide
        east = start[c + 2] if cx + 1 < wide else start[c + 1]  # the cell and its east neighbour: one run
        north, north_end = 0, 0  # the three cells to the north: one run
        if cy + 1 < tall:
            north = start[c + wide - 1] if cx > 0 else start[c + wide]
            north_end = start[c + wide + 2] if cx + 1 < wide else start[c + wide + 1]
        for a in range(start[c], start[c + 1]):
            x, y = xs[a], ys[a]
            k = _within(a + 1, east, x, y, xs, ys, reach, found, 0)
            k = _within(north, north_end, x, y, xs, ys, reach, found, k)
            _pair(a, found[:k], active, tally, parent, order, stamp, best, carried)
    heard, active_heard = scratch[:n], scratch[n: 2 * n]
    roots = 0
    for p in range(count):
        heard[order[p]], active_heard[order[p]] = tally[p] % ACTIVE, tally[p] // ACTIVE
        roots += int(_root(parent, p) == p)
    _settle(t, z, status, theta, present, bset, rows, heard, active_heard, best, roots)
    return True


@njit(cache=True)
def _sort_by_cell(z, status, low_x, low_y, inv, wide, start, count):
    """The robots present sorted by cell (rows of ``wide`` cells; a counting sort, ascending index within a cell,
    ``start`` the cells' starts): their indices, x, y and activity in that order."""
    n = z.size
    home = np.empty(n, dtype=np.int64)
    for i in range(n):
        if status[i] != REMOVED:
            c = int((z[i].imag - low_y) * inv) * wide + int((z[i].real - low_x) * inv)
            home[i] = c
            start[c + 1] += 1
    for c in range(start.size - 1):
        start[c + 1] += start[c]
    fill = start[:-1].copy()
    order = np.empty(count, dtype=np.int64)
    xs, ys = np.empty(count), np.empty(count)
    active = np.empty(count, dtype=np.int64)
    for i in range(n):
        if status[i] != REMOVED:
            p = fill[home[i]]
            fill[home[i]] += 1
            order[p], xs[p], ys[p] = i, z[i].real, z[i].imag
            active[p] = int(status[i] == FORAGE or status[i] == RETURN)
    return order, xs, ys, active


@njit(cache=True)
def _within(first, end, x, y, xs, ys, reach, found, k):
    """Append to ``found[k:]`` the robots first..end within reach of (x, y); return the new count.

    Without a branch: a third of the robots tested are within reach, and a branch on each would be mispredicted
    as often (every robot is written, and the count moves on past those within reach only).
    """
    for b in range(first, end):
        dx, dy = xs[b] - x, ys[b] - y
        found[k] = b
        k += int(dx * dx + dy * dy <= reach)
    return k


@njit(cache=True)
def _pair(a, found, active, tally, parent, order, stamp, best, carried):
    """Robot a hears the robots ``found`` and they hear it: the tallies, the components and carried readings.

    One loop a concern (the tallies; the components; the readings): 8 % faster than one loop doing all three.
    """
    root, mine = _root(parent, a), 1 + active[a] * ACTIVE
    heard_active = 0
    for m in range(found.size):
        b = found[m]
        heard_active += active[b]
        tally[b] += mine
    for m in range(found.size):
        b = found[m]
        if parent[b] != root:  # (b's parent the root: already joined, the common case)
            other = _root(parent, b)
            if other != root:  # the smaller root stays a root: root is one still
                parent[max(root, other)] = min(root, other)
                root = min(root, other)
    if carried:
        for m in range(found.size):
            i, j = order[a], order[found[m]]
            _fresher(i, j, stamp, best)
            _fresher(j, i, stamp, best)
    tally[a] += found.size + heard_active * ACTIVE


@njit(cache=True)
def _fresher(i, j, stamp, best):
    """Robot i hears j: j's reading becomes i's best if fresher (among equals: its own, else the lowest index)."""
    b = best[i]
    if stamp[j] > stamp[b] or (stamp[j] == stamp[b] and b != i and j < b):
        best[i] = j


@njit(cache=True)
def _settle(t, z, status, theta, present, bset, rows, heard, active_heard, best, roots):
    """The visit's sums into beliefs (as :func:`_estimate_n` and :func:`_read_theta` on listed links) and the
    graph's components (``roots``, counted by the visit) and mean degree."""
    n = z.size
    gossip = int(bset[ESTIMATE]) == GOSSIP
    mix, share, total = bset[MIX], rows[SHARE], rows[SCRATCH]
    links = 0
    for i in range(n):
        if status[i] == REMOVED:
            continue
        own = int(status[i] == FORAGE or status[i] == RETURN)
        if gossip:
            share[i] = (1.0 - mix) * (total[i] / (heard[i] + 1)) + mix * own
            rows[N, i] = share[i] * present
        else:
            rows[N, i] = (active_heard[i] + own) * present / (heard[i] + 1)
        links += heard[i]
    if int(bset[THETA_SOURCE]) == BEACON:
        _read_theta(t, z, status, theta, best[:1], best[:0], False, bset, rows)  # (the beacon reads no links)
    else:
        stamp, value, new_stamp, new_value = rows[STAMP], rows[THETA], rows[SCRATCH], rows[SCRATCH_2]
        for i in range(n):
            new_stamp[i], new_value[i] = stamp[best[i]], value[best[i]]
        for i in range(n):
            if status[i] != REMOVED:
                stamp[i], value[i] = new_stamp[i], new_value[i]
    bset[COMPONENTS] = roots
    bset[DEGREE] = links / present if present else 0.0


@njit(cache=True)
def nearest(z, status, k):
    """Each robot present hears its k nearest others present (ties to the lower index), listed ascending."""
    n = z.size
    heads = np.zeros(n + 1, dtype=np.int64)
    links = np.empty(n * k, dtype=np.int64)
    best = np.empty(k, dtype=np.int64)
    gap = np.empty(k, dtype=np.float64)
    used = 0
    for i in range(n):
        if status[i] != REMOVED:
            found = 0
            for j in range(n):
                if j == i or status[j] == REMOVED:
                    continue
                d = abs(z[j] - z[i])
                if found < k or d < gap[found - 1]:
                    m = found if found < k else k - 1
                    while m > 0 and gap[m - 1] > d:  # insert, keeping the earlier index first on a tie
                        gap[m], best[m] = gap[m - 1], best[m - 1]
                        m -= 1
                    gap[m], best[m] = d, j
                    found = min(found + 1, k)
            chosen = np.sort(best[:found])
            links[used: used + found] = chosen
            used += found
        heads[i + 1] = used
    return heads, links[:used]


@njit(cache=True)
def _present_links(heads, links, status):
    """The given links between robots still present."""
    n = status.size
    out_heads = np.zeros(n + 1, dtype=np.int64)
    out = np.empty(links.size, dtype=np.int64)
    used = 0
    for i in range(n):
        if status[i] != REMOVED:
            for m in range(heads[i], heads[i + 1]):
                j = links[m]
                if status[j] != REMOVED:
                    out[used] = j
                    used += 1
        out_heads[i + 1] = used
    return out_heads, out[:used]


@njit(cache=True)
def _estimate_n(status, present, heads, links, complete, bset, rows):
    """Each robot's n: the count of active robots heard, scaled; or one round of gossip."""
    n = status.size
    if int(bset[ESTIMATE]) == COUNT:
        heard_active = 0
        if complete:
            for j in range(n):
                heard_active += int(status[j] == FORAGE or status[j] == RETURN)
        for i in range(n):
            if status[i] == REMOVED:
                continue
            if complete:
                active, heard = heard_active, present
            else:
                active, heard = int(status[i] == FORAGE or status[i] == RETURN), 1
                for m in range(heads[i], heads[i + 1]):
                    j = links[m]
                    active += int(status[j] == FORAGE or status[j] == RETURN)
                    heard += 1
            rows[N, i] = active * present / heard
        return
    mix, share, fresh = bset[MIX], rows[SHARE], rows[SCRATCH]
    total = 0.0
    if complete:
        for j in range(n):
            if status[j] != REMOVED:
                total += share[j]
    for i in range(n):
        if status[i] == REMOVED:
            continue
        if complete:
            mean = total / present
        else:
            heard, acc = 1, share[i]
            for m in range(heads[i], heads[i + 1]):
                acc += share[links[m]]
                heard += 1
            mean = acc / heard
        own = 1.0 if status[i] == FORAGE or status[i] == RETURN else 0.0
        fresh[i] = (1.0 - mix) * mean + mix * own
    for i in range(n):
        if status[i] != REMOVED:
            share[i] = fresh[i]
            rows[N, i] = fresh[i] * present


@njit(cache=True)
def _read_theta(t, z, status, theta, heads, links, complete, bset, rows):
    """Beacon: the robots within range read theta. Carried: each takes the freshest reading it hears."""
    n = status.size
    if int(bset[THETA_SOURCE]) == BEACON:
        reach = bset[BEACON_RANGE]
        for i in range(n):
            if status[i] != REMOVED and abs(z[i]) <= reach:
                rows[THETA, i], rows[STAMP, i] = theta, t
        return
    stamp, value, new_stamp, new_value = rows[STAMP], rows[THETA], rows[SCRATCH], rows[SCRATCH_2]
    freshest = -1
    if complete:
        for j in range(n):
            if status[j] != REMOVED and (freshest < 0 or stamp[j] > stamp[freshest]):
                freshest = j
    for i in range(n):
        if status[i] == REMOVED:
            continue
        best = freshest if complete else i
        if not complete:
            for m in range(heads[i], heads[i + 1]):  # (in any order: among equals, its own, else the lowest index)
                j = links[m]
                if stamp[j] > stamp[best] or (stamp[j] == stamp[best] and best != i and j < best):
                    best = j
        new_stamp[i], new_value[i] = stamp[best], value[best]
    for i in range(n):
        if status[i] != REMOVED:
            stamp[i], value[i] = new_stamp[i], new_value[i]


@njit(cache=True)
def errors(status, active, theta, bset, rows):
    """Mean and standard deviation (over robots present) of belief - truth, for n and for theta."""
    n = status.size
    count, sum_n, sum_t = 0, 0.0, 0.0
    for i in range(n):
        if status[i] != REMOVED:
            count += 1
            sum_n += rows[N, i] - active
            sum_t += rows[THETA, i] - theta
    if count == 0:
        bset[ERR_N], bset[SD_N], bset[ERR_THETA], bset[SD_THETA] = 0.0, 0.0, 0.0, 0.0
        return
    mean_n, mean_t = sum_n / count, sum_t / count
    sq_n, sq_t = 0.0, 0.0
    for i in range(n):
        if status[i] != REMOVED:
            sq_n += (rows[N, i] - active - mean_n) ** 2
            sq_t += (rows[THETA, i] - theta - mean_t) ** 2
    bset[ERR_N], bset[SD_N] = mean_n, math.sqrt(sq_n / count)
    bset[ERR_THETA], bset[SD_THETA] = mean_t, math.sqrt(sq_t / count)


@njit(cache=True)
def connectivity(status, present, heads, links, complete, bset):
    """The graph's connected components (as undirected) and mean degree (links heard per robot present)."""
    if present == 0:
        bset[COMPONENTS], bset[DEGREE] = 0.0, 0.0
        return
    if complete:
        bset[COMPONENTS], bset[DEGREE] = 1.0, present - 1.0
        return
    bset[COMPONENTS] = components(status, heads, links, 1 if int(bset[GRAPH]) == NEAREST else 0)
    bset[DEGREE] = links.size / present


@njit(cache=True)
def components(status, heads, links, directed=1):
    """How many connected components the robots present form (links read as undirected).

    ``directed`` 0 says every link is listed both ways (disc and given graphs), so one way is read.
    """
    n = status.size
    parent = np.arange(n)
    for i in range(n):
        for m in range(heads[i], heads[i + 1]):
            if links[m] < i and directed == 0:
                continue  # an undirected graph lists each edge both ways: once is enough
            a, b = _root(parent, i), _root(parent, links[m])
            if a != b:
                parent[max(a, b)] = min(a, b)
    count = 0
    for i in range(n):
        if status[i] != REMOVED and _root(parent, i) == i:
            count += 1
    return count


@njit(cache=True)
def _root(parent, i):
    while parent[i] != i:
        parent[i] = parent[parent[i]]
        i = parent[i]
    return i


@njit(cache=True)
def mean_exact(values, mask):
    """The mean of ``values[mask]``, exactly the common value when all are equal (NaN when none)."""
    total, count, first, same = 0.0, 0, math.nan, True
    for i in range(values.size):
        if mask[i]:
            if count == 0:
                first = values[i]
            elif values[i] != first:
                same = False
            total += values[i]
            count += 1
    if count == 0:
        return math.nan
    return first if same else total / count
