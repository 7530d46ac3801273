"""Compiled kernels of the per-step lateral work (numba ``@njit(cache=True)``).

Each kernel is a loop over the vehicles of a group that does in one call what a chain of
numpy operations on small arrays did before (each of those costs about 1.5 us however few
vehicles there are, so a step of 12 vehicles was ~270 such calls): projection on the desired
path, the error rates, the control laws' per-step work (V2V and recorded-path look-ups), the
RK4 step of the bicycle model, the divergence checks. The arithmetic is written in the
same order as the numpy code it replaced (kept as the reference in the unit tests), so the
results agree to the last bit or within 1e-12.

Compiled once per machine: ``cache=True`` keeps the machine code next to this file
(``__pycache__``); :func:`latcosim.studies.bench.compile_seconds` reports what the first import
of a fresh cache costs (see ``latcosim bench``). The kernels are written as plain functions and
compiled by name at the end of the module (:data:`KERNELS`, :data:`INLINED`), not decorated:
mutmut mutates only undecorated functions, and with ``NUMBA_DISABLE_JIT=1`` (``njit`` then
returns the function itself) its mutants run as Python (tests/README.md). A kernel calling
another finds the other's compiled dispatcher in the module's globals when it is compiled (at
its first call, after the module has run). Units as in the modules that call them: positions
[m], angles [rad], speeds [m/s], arc lengths [m].
"""

from __future__ import annotations

import inspect
import math

import numba
import numpy as np
from numba import njit

TWO_PI = 2.0 * math.pi

# ---------------------------------------------------------------------------------------
# Scalar helpers (numpy's semantics, so results stay the same as the numpy code's).


def _mod(a, b):
    """``np.mod(a, b)`` for floats (the sign of ``b``), as numpy computes it."""
    m = np.fmod(a, b)
    if m != 0.0:
        if (b < 0.0) != (m < 0.0):
            m += b
    else:
        m = math.copysign(0.0, b)
    return m


def wrap(angle):
    """An angle [rad] wrapped to (-pi, pi] (:func:`latcosim.road.path.wrap_angle`)."""
    return math.pi - _mod(math.pi - angle, TWO_PI)


def _floor_div(i, n):
    """Python's ``i // n`` and ``i % n`` for ints (``n > 0``)."""
    q = i // n
    return q, i - q * n


# ---------------------------------------------------------------------------------------
# The desired path (:class:`latcosim.road.path.DesiredPath`). ``meta``: spacing [m], back
# (samples searched behind the hint), width (segments searched), n (samples of a lap or of
# the path), closed (1.0 / 0.0), turn (heading gain of a lap [rad]), length [m].


def _interpolate_one(l, samples, meta):
    """``(x, y, heading, curvature)`` at arc length ``l`` [m], linear between samples."""
    spacing, n, closed, turn = meta[0], int(meta[3]), meta[4] != 0.0, meta[5]
    u = l / spacing
    i = math.floor(u)
    lap = 0
    if closed:
        lap, k = _floor_div(i, n)
    else:
        i = min(max(i, 0), n - 2)
        k = i
    f = u - i
    x0, y0, h0, c0 = samples[0, k], samples[1, k], samples[2, k], samples[3, k]
    x1, y1, h1, c1 = samples[4, k], samples[5, k], samples[6, k], samples[7, k]
    if closed:
        h0 = h0 + lap * turn
        h1 = h1 + (lap + samples[8, k]) * turn
    return (x0 + f * (x1 - x0), y0 + f * (y1 - y0), h0 + f * (h1 - h0),
            c0 + f * (c1 - c0))


def interpolate_path(l, samples, meta, out):
    """Rows ``(x, y, heading, curvature)`` at arc lengths ``l`` (n,), into ``out`` (4, n)."""
    for j in range(l.size):
        out[0, j], out[1, j], out[2, j], out[3, j] = _interpolate_one(l[j], samples, meta)


def _project_one(px, py, hint, segments, meta):
    """Closest point of ``(px, py)`` on the segments searched around ``hint``: its arc
    length [m] and signed offset [m] (left positive)."""
    spacing, back, width, n = meta[0], int(meta[1]), int(meta[2]), int(meta[3])
    closed = meta[4] != 0.0
    start = math.floor(hint / spacing) - back
    if closed:
        first = _floor_div(start, n)[1]
    else:
        start = min(max(start, 0), max(n - width - 1, 0))
        first = start
    best, best_d2, best_t, best_rx, best_ry = 0, math.inf, 0.0, 0.0, 0.0
    for j in range(width):
        k = first + j
        rx, ry = px - segments[0, k], py - segments[1, k]
        sx, sy = segments[2, k], segments[3, k]
        t = (rx * sx + ry * sy) / segments[4, k]
        t = min(max(t, 0.0), 1.0)
        dx, dy = rx - t * sx, ry - t * sy
        d2 = dx * dx + dy * dy
        if d2 < best_d2:
            best, best_d2, best_t, best_rx, best_ry = j, d2, t, rx, ry
    k = first + best
    cross = segments[2, k] * best_ry - segments[3, k] * best_rx
    distance = math.sqrt(best_d2)
    offset = distance if cross >= 0.0 else -distance
    return (start + best + best_t) * spacing, offset


def project_path(px, py, hint, segments, samples, meta, out):
    """:meth:`latcosim.road.path.DesiredPath.project`: rows ``(l, e_lat, heading, curvature)``
    of each point, into ``out`` (4, n)."""
    closed, length = meta[4] != 0.0, meta[6]
    for j in range(px.size):
        l, e_lat = _project_one(px[j], py[j], hint[j], segments, meta)
        at = l if closed else min(max(l, 0.0), length)
        _, _, heading, curvature = _interpolate_one(at, samples, meta)
        out[0, j], out[1, j], out[2, j], out[3, j] = l, e_lat, heading, curvature


# Rows of the packed observation (:func:`track`, :class:`latcosim.controllers.base.Observation`).
OBS_X, OBS_Y, OBS_PSI, OBS_VX, OBS_VY, OBS_R, OBS_L, OBS_E_LAT, OBS_E_HEADING = range(9)
OBS_E_LAT_RATE, OBS_E_HEADING_RATE, OBS_L_RATE, OBS_CURVATURE, OBS_HEADING = range(9, 14)
OBS_ROWS = 14


def _rates(e_lat, e_heading, curvature, vx, vy, r):
    """:func:`latcosim.vehicle.tracking.error_rates` of one vehicle: ``(d e_lat/dt, d e_heading/dt,
    dl/dt)``."""
    cos, sin = math.cos(e_heading), math.sin(e_heading)
    l_rate = (vx * cos - vy * sin) / (1.0 - curvature * e_lat)
    return vx * sin + vy * cos, r - curvature * l_rate, l_rate


def track(state, vx, hint, segments, samples, meta, out):
    """Step 2 of the loop for a group: the C.G.s (rows of ``state``: X, Y, psi, vy, r)
    projected on the desired path around ``hint``, the errors and their rates, packed as
    the rows ``OBS_*`` of ``out`` (:data:`OBS_ROWS`, n)."""
    n = vx.size
    closed, length = meta[4] != 0.0, meta[6]
    for j in range(n):
        x, y, psi, vy, r = state[j, 0], state[j, 1], state[j, 2], state[j, 3], state[j, 4]
        l, e_lat = _project_one(x, y, hint[j], segments, meta)
        at = l if closed else min(max(l, 0.0), length)
        _, _, heading, curvature = _interpolate_one(at, samples, meta)
        e_heading = wrap(psi - heading)
        e_lat_rate, e_heading_rate, l_rate = _rates(e_lat, e_heading, curvature, vx[j], vy, r)
        out[OBS_X, j], out[OBS_Y, j], out[OBS_PSI, j] = x, y, psi
        out[OBS_VX, j], out[OBS_VY, j], out[OBS_R, j] = vx[j], vy, r
        out[OBS_L, j], out[OBS_E_LAT, j], out[OBS_E_HEADING, j] = l, e_lat, e_heading
        out[OBS_E_LAT_RATE, j], out[OBS_E_HEADING_RATE, j] = e_lat_rate, e_heading_rate
        out[OBS_L_RATE, j], out[OBS_CURVATURE, j], out[OBS_HEADING, j] = l_rate, curvature, \
            heading


# ---------------------------------------------------------------------------------------
# Control laws' shared parts. ``gains``: k_p[0], k_p[1], k_d[0], k_d[1], then k_lp[0..w),
# k_ld[0..w); ``vehicle``: a, b, Cf, Cr, m, Iz.


def _feedback(gains, e_lat, e_heading, e_lat_rate, e_heading_rate):
    """``-K_P e - K_D e_dot`` (:func:`latcosim.controllers.base.feedback`)."""
    total = gains[0] * e_lat + gains[1] * e_heading
    if gains[2] != 0.0:
        total = total + gains[2] * e_lat_rate
    if gains[3] != 0.0:
        total = total + gains[3] * e_heading_rate
    return -total


def _k_ff(vehicle, vx, k_theta):
    """:func:`latcosim.controllers.gains.feedforward_gain` [m] at speed ``vx``."""
    a, b, cf, cr, m = vehicle[0], vehicle[1], vehicle[2], vehicle[3], vehicle[4]
    return a + b + m * (vx * vx) / (a + b) * (b / cf - a / cr + a / cr * k_theta) - b * k_theta


# ---------------------------------------------------------------------------------------
# Ring buffers (:class:`latcosim.information.history.History`): ``values`` (capacity, rows,
# channels), sample k of a row in slot k % capacity; ``count`` samples so far per row.


def append_rows(values, count, newest, mask, sample):
    """Append ``sample[row]`` to the rows where ``mask``; returns the fewest and most
    samples of any row."""
    capacity = values.shape[0]
    rows = count.size
    for row in range(rows):
        if mask[row]:
            slot = count[row] % capacity
            for c in range(values.shape[2]):
                values[slot, row, c] = sample[row, c]
                newest[row, c] = sample[row, c]
            count[row] += 1
    fewest = count[0] if rows else 0
    most = fewest
    for row in range(rows):
        fewest = min(fewest, count[row])
        most = max(most, count[row])
    return fewest, most


def _clip_sample(k, count, capacity):
    """Sample number ``k`` clipped to a row's stored ones."""
    oldest = max(count - capacity, 0)
    newest = max(count - 1, 0)
    return min(max(k, oldest), newest)


def receive_messages(values, count, pointer, l, width):
    """:meth:`latcosim.information.v2v.MessageBuffers.receive`: the messages bracketing each row's
    arc length ``l`` [m] among ``width`` from two before its pointer, interpolated (rows x
    channels, channel 0 is the sender's ``l``), and whether a pair brackets ``l``. Moves
    the pointers as the numpy code did (one scan, stopped at the first message past ``l``:
    O(1) per row while the pointer follows)."""
    capacity, channels = values.shape[0], values.shape[2]
    rows = count.size
    mixed = np.zeros((rows, channels))
    valid = np.zeros(rows, np.bool_)
    for row in range(rows):
        c = count[row]
        start = pointer[row] - 2
        # at: the messages at or before l in the window (their l is sorted).
        at = 0
        while at < width:
            k = _clip_sample(start + at, c, capacity)
            if values[k % capacity, row, 0] <= l[row]:
                at += 1
            else:
                break
        below = at - 1
        # The pair (i0, i0 + 1) ends at the newest message at the latest: at l equal to the
        # newest message's l, ``below`` is the newest (or a copy of it, the window clipped past
        # it), and the pair before it brackets l (l0 <= l <= l1).
        i0 = max(min(below, width - 2, max(c - 1, 0) - start - 1), 0)
        k0 = _clip_sample(start + i0, c, capacity)
        k1 = _clip_sample(start + i0 + 1, c, capacity)
        s0, s1 = k0 % capacity, k1 % capacity
        l0, l1 = values[s0, row, 0], values[s1, row, 0]
        ok = below >= 0 and l0 <= l[row] and l[row] <= l1 and l1 > l0
        if ok:
            f = (l[row] - l0) / (l1 - l0)
            for ch in range(channels):
                first = values[s0, row, ch]
                mixed[row, ch] = first + f * (values[s1, row, ch] - first)
            pointer[row] = k0
        else:
            last = _clip_sample(start + width - 1, c, capacity)
            if l[row] > values[last % capacity, row, 0]:
                pointer[row] = last - 2
        valid[row] = ok
    return mixed, valid


def lfp_steer(obs, followers, senders, gains, vehicle, k_ff, width, values, count, pointer,
              buffer_width, out, valid, outgoing):
    """The LFP law of a group (:class:`latcosim.controllers.learn_from_predecessor.
    LearnFromPredecessor`) on the packed observation ``obs``: steering [rad], ``u_l``
    [rad] (rows of ``out``), ``v2v_valid`` (into ``valid``), and the followers' outgoing
    messages (into ``outgoing``: rows x (l, y.., dy.., u_l)) of the senders. Receives from
    the ring buffers first (moving the pointers)."""
    n = obs.shape[1]
    steer, u_l = out[0], out[1]
    for j in range(n):
        u_l[j] = (k_ff if math.isfinite(k_ff) else _k_ff(vehicle, obs[OBS_VX, j], gains[1])) \
            * obs[OBS_CURVATURE, j]
    valid[:] = True
    rows = followers.size
    if rows:
        query = np.empty(rows)
        for row in range(rows):
            query[row] = obs[OBS_L, followers[row]]
        msg, ok = receive_messages(values, count, pointer, query, buffer_width)
        for row in range(rows):
            learned = msg[row, 1 + 2 * width]
            for k in range(width):
                learned = learned + (gains[4 + k] * msg[row, 1 + k]
                                     + gains[4 + width + k] * msg[row, 1 + width + k])
            f = followers[row]
            if ok[row]:
                u_l[f] = learned
            valid[f] = ok[row]
        for row in range(rows):
            s = senders[row]
            l_rate = obs[OBS_L_RATE, s]
            if not abs(l_rate) > 1e-6:
                l_rate = math.inf
            outgoing[row, 0] = obs[OBS_L, s]
            for k in range(width):
                y = obs[OBS_E_LAT, s] if k == 0 else obs[OBS_E_HEADING, s]
                rate = obs[OBS_E_LAT_RATE, s] if k == 0 else obs[OBS_E_HEADING_RATE, s]
                outgoing[row, 1 + k] = y
                outgoing[row, 1 + width + k] = rate / l_rate
            outgoing[row, 1 + 2 * width] = u_l[s]
    for j in range(n):
        steer[j] = _feedback(gains, obs[OBS_E_LAT, j], obs[OBS_E_HEADING, j],
                             obs[OBS_E_LAT_RATE, j], obs[OBS_E_HEADING_RATE, j]) + u_l[j]


def send_messages(values, count, newest, sample, min_spacing, delivered):
    """:meth:`latcosim.information.v2v.MessageBuffers.send` of packed messages ``sample`` (rows x
    (l, channels...)): kept on the rows ``delivered`` where the sender's ``l`` advanced by
    ``min_spacing`` [m] (or the row is empty). Returns the fewest and most samples."""
    mask = np.empty(count.size, np.bool_)
    for row in range(count.size):
        mask[row] = delivered[row] and (sample[row, 0] >= newest[row, 0] + min_spacing
                                        or count[row] == 0)
    return append_rows(values, count, newest, mask, sample)


def lfp_steer_send(obs, followers, senders, gains, vehicle, k_ff, width, values, count,
                   pointer, buffer_width, out, valid, outgoing, newest, min_spacing, delivered):
    """:func:`lfp_steer`, then :func:`send_messages` of its outgoing messages (the ideal
    channel: every message delivered at once) in one call. Returns the fewest and most
    samples of any row."""
    lfp_steer(obs, followers, senders, gains, vehicle, k_ff, width, values, count, pointer,
              buffer_width, out, valid, outgoing)
    return send_messages(values, count, newest, outgoing, min_spacing, delivered)


def record_poses(values, count, newest, x, y, psi, visible, min_spacing):
    """:meth:`latcosim.information.sensing.RecordedPaths.record`: append the sensed poses where the
    predecessor moved ``min_spacing`` [m] since the last recorded one (or the row is empty)
    and is ``visible``; channels x, y, psi, s. Returns the fewest and most samples."""
    rows = count.size
    mask = np.empty(rows, np.bool_)
    sample = np.empty((rows, 4))
    for row in range(rows):
        moved = math.hypot(x[row] - newest[row, 0], y[row] - newest[row, 1])
        s = newest[row, 3] + moved
        empty = count[row] == 0
        mask[row] = (moved >= min_spacing or empty) and visible[row]
        sample[row, 0], sample[row, 1], sample[row, 2] = x[row], y[row], psi[row]
        sample[row, 3] = 0.0 if empty else s
    return append_rows(values, count, newest, mask, sample)


def _segment_d2(values, row, k0, k1, capacity, px, py):
    """Squared distance of ``(px, py)`` from the segment between samples ``k0, k1`` of a
    row, and the fraction along it."""
    s0, s1 = k0 % capacity, k1 % capacity
    x0, y0 = values[s0, row, 0], values[s0, row, 1]
    sx, sy = values[s1, row, 0] - x0, values[s1, row, 1] - y0
    seg2 = sx * sx + sy * sy
    if not seg2 > 0.0:
        seg2 = 1.0
    rx, ry = px - x0, py - y0
    t = (rx * sx + ry * sy) / seg2
    t = min(max(t, 0.0), 1.0)
    dx, dy = rx - t * sx, ry - t * sy
    return dx * dx + dy * dy, t, sx * ry - sy * rx


LOCAL_REACH = 8
"""Segments the recorded-path search looks past a local minimum of the distance before it
stops (:func:`project_recorded`)."""


def project_recorded(values, count, pointer, px, py, psi, back, width, span, local, out):
    """:meth:`latcosim.information.sensing.RecordedPaths.project`: rows ``(s, e_lat, e_heading,
    curvature)`` of the followers' C.G.s on their recorded paths, into ``out`` (4, rows);
    moves the pointers. The search covers the ``width`` samples from ``back`` before the pointer;
    ``local`` walks from the pointer's segment towards smaller distances and stops once
    :data:`LOCAL_REACH` segments either way are no closer (a few segments a step instead of
    ``width - 1``; ``local`` false scans them all, the reference)."""
    capacity = values.shape[0]
    rows = count.size
    for row in range(rows):
        c = count[row]
        start = pointer[row] - back
        x, y = px[row], py[row]
        if local:
            # The pointer's own segment, where the window starts back samples before it.
            best = min(back, width - 2)
            k = _clip_sample(start + best, c, capacity)
            best_d2, best_t, best_cross = _segment_d2(
                values, row, k, _clip_sample(start + best + 1, c, capacity), capacity, x, y)
            moved = True
            while moved:
                moved = False
                for direction in (1, -1):
                    for step in range(1, LOCAL_REACH + 1):
                        j = best + direction * step
                        if j < 0 or j > width - 2:
                            break
                        d2, t, cross = _segment_d2(
                            values, row, _clip_sample(start + j, c, capacity),
                            _clip_sample(start + j + 1, c, capacity), capacity, x, y)
                        if d2 < best_d2 or (d2 == best_d2 and j < best):
                            best, best_d2, best_t, best_cross = j, d2, t, cross
                            moved = True
                            break
                    if moved:
                        break
        else:
            best, best_d2, best_t, best_cross = 0, math.inf, 0.0, 0.0
            for j in range(width - 1):
                d2, t, cross = _segment_d2(
                    values, row, _clip_sample(start + j, c, capacity),
                    _clip_sample(start + j + 1, c, capacity), capacity, x, y)
                if d2 < best_d2:
                    best, best_d2, best_t, best_cross = j, d2, t, cross
        k0 = _clip_sample(start + best, c, capacity)
        k1 = _clip_sample(start + best + 1, c, capacity)
        s0, s1 = k0 % capacity, k1 % capacity
        distance = math.sqrt(best_d2)
        e_lat = distance if best_cross >= 0.0 else -distance
        psi0, sr0 = values[s0, row, 2], values[s0, row, 3]
        psi_ref = psi0 + best_t * (values[s1, row, 2] - psi0)
        s_ref = sr0 + best_t * (values[s1, row, 3] - sr0)
        pointer[row] = k0
        # d theta_ref / ds by a central difference over span samples each way.
        e0 = _clip_sample(k0 - span, c, capacity) % capacity
        e1 = _clip_sample(k0 + span, c, capacity) % capacity
        ds = values[e1, row, 3] - values[e0, row, 3]
        curvature = (values[e1, row, 2] - values[e0, row, 2]) / ds if ds > 0.0 else 0.0
        # Past the newest sample the recorded path goes on straight along the last yaw.
        newest = c - 1
        if k1 == newest and (k0 == k1 or best_t >= 1.0 - 1e-12):
            last = newest % capacity
            lx, ly, yaw = values[last, row, 0], values[last, row, 1], values[last, row, 2]
            dx, dy = x - lx, y - ly
            along = dx * math.cos(yaw) + dy * math.sin(yaw)
            if along > 0.0:
                e_lat = -dx * math.sin(yaw) + dy * math.cos(yaw)
                s_ref = values[last, row, 3] + along
                psi_ref = yaw
                curvature = 0.0
        out[0, row], out[1, row] = s_ref, e_lat
        out[2, row], out[3, row] = wrap(psi[row] - psi_ref), curvature


def ff_steer(obs, leaders, followers, senders, gains, vehicle, k_ff, reference, steer):
    """The FF law's steering [rad] (:class:`latcosim.controllers.feedback_feedforward.
    FeedbackFeedforward`): leaders on the desired path (packed observation ``obs``),
    followers on their recorded paths (``reference``: rows s, e_lat, e_heading, curvature
    of :func:`project_recorded`), into ``steer``."""
    for j in range(leaders.size):
        i = leaders[j]
        ff = k_ff if math.isfinite(k_ff) else _k_ff(vehicle, obs[OBS_VX, i], gains[1])
        steer[i] = _feedback(gains, obs[OBS_E_LAT, i], obs[OBS_E_HEADING, i],
                             obs[OBS_E_LAT_RATE, i], obs[OBS_E_HEADING_RATE, i]) \
            + ff * obs[OBS_CURVATURE, i]
    for row in range(followers.size):
        i = followers[row]
        e_lat, e_heading, curvature = reference[1, row], reference[2, row], reference[3, row]
        e_lat_rate, e_heading_rate, _ = _rates(e_lat, e_heading, curvature, obs[OBS_VX, i],
                                               obs[OBS_VY, i], obs[OBS_R, i])
        ff = k_ff if math.isfinite(k_ff) else _k_ff(vehicle, obs[OBS_VX, i], gains[1])
        steer[i] = _feedback(gains, e_lat, e_heading, e_lat_rate, e_heading_rate) \
            + ff * curvature


# ---------------------------------------------------------------------------------------
# The dynamic bicycle with linear tyres (:func:`latcosim.vehicle.bicycle.step`).


def bicycle_step(state, delta, steer_rate, vx, substeps, h, v_min, vehicle):
    """:func:`bicycle_step_into` a new array (n, 5)."""
    out = np.empty((vx.size, 5))
    bicycle_step_into(state, delta, steer_rate, vx, substeps, h, v_min, vehicle, out)
    return out


def bicycle_step_into(state, delta, steer_rate, vx, substeps, h, v_min, vehicle, out):
    """RK4 in ``substeps`` sub-steps of ``h`` [s] of the paper's model for each vehicle
    (rows of ``state``: X, Y, psi, vy, r), the steering ramping from ``delta`` at
    ``steer_rate`` [rad/s]; the same arithmetic, in the same order, as
    :func:`latcosim.vehicle.bicycle.step`'s numpy code. The new state goes into ``out`` (n, 5)."""
    a, b, cf, cr, m, iz = vehicle[0], vehicle[1], vehicle[2], vehicle[3], vehicle[4], vehicle[5]
    half, sixth = 0.5 * h, h / 6.0
    kx = np.empty(4)
    ky = np.empty(4)
    kpsi = np.empty(4)
    kvy = np.empty(4)
    kr = np.empty(4)
    spsi = np.empty(4)
    svy = np.empty(4)
    for j in range(vx.size):
        x, y, psi, vy, r = state[j, 0], state[j, 1], state[j, 2], state[j, 3], state[j, 4]
        u, rate = vx[j], steer_rate[j]
        v = max(u, v_min)
        to_middle, to_end = rate * half, rate * h
        for step in range(substeps):
            start = delta[j] + rate * (step * h) if step else delta[j]
            middle = start + to_middle
            end = start + to_end
            for i in range(4):
                if i == 0:
                    p_i, vy_i, r_i = psi, vy, r
                else:
                    w = h if i == 3 else half
                    p_i, vy_i, r_i = psi + w * kpsi[i - 1], vy + w * kvy[i - 1], \
                        r + w * kr[i - 1]
                d = start if i == 0 else (end if i == 3 else middle)
                front = cf * (d - (vy_i + a * r_i) / v) * math.cos(d)
                rear = cr * ((vy_i - b * r_i) / v)
                kpsi[i] = r_i
                kvy[i] = (front - rear) / m - u * r_i
                kr[i] = (a * front + b * rear) / iz
                spsi[i], svy[i] = p_i, vy_i
            for i in range(4):
                cos, sin = math.cos(spsi[i]), math.sin(spsi[i])
                kx[i] = u * cos - svy[i] * sin
                ky[i] = u * sin + svy[i] * cos
            x = x + sixth * (kx[0] + 2.0 * kx[1] + 2.0 * kx[2] + kx[3])
            y = y + sixth * (ky[0] + 2.0 * ky[1] + 2.0 * ky[2] + ky[3])
            psi = psi + sixth * (kpsi[0] + 2.0 * kpsi[1] + 2.0 * kpsi[2] + kpsi[3])
            vy = vy + sixth * (kvy[0] + 2.0 * kvy[1] + 2.0 * kvy[2] + kvy[3])
            r = r + sixth * (kr[0] + 2.0 * kr[1] + 2.0 * kr[2] + kr[3])
        out[j, 0], out[j, 1], out[j, 2], out[j, 3], out[j, 4] = x, y, psi, vy, r


def steer_hold(command, previous, has_previous, max_steer, dt):
    """:func:`steer_hold_into` new arrays: ``(steer, ramp)``."""
    steer, ramp = np.empty(command.size), np.empty(command.size)
    steer_hold_into(command, previous, has_previous, max_steer, dt, steer, ramp)
    return steer, ramp


def steer_hold_into(command, previous, has_previous, max_steer, dt, steer, ramp):
    """Step 3-4's steering: the command clipped to ``max_steer`` [rad] and the first-order
    hold's rate [rad/s] (from the last two commands, its end clipped too; zero without a
    previous command), into ``steer`` and ``ramp``."""
    for j in range(command.size):
        steer[j] = min(max(command[j], -max_steer), max_steer)
        ramp[j] = 0.0
        if has_previous:
            end = min(max(2.0 * steer[j] - previous[j], -max_steer), max_steer)
            ramp[j] = (end - steer[j]) / dt


def poses(state, to_front):
    """:func:`poses_into` a new array (3, n)."""
    out = np.empty((3, state.shape[0]))
    poses_into(state, to_front, out)
    return out


def poses_into(state, to_front, out):
    """Rows ``(x, y, SUMO angle [deg])`` of the front bumpers ``to_front`` [m] ahead of the
    C.G.s (:func:`latcosim.vehicle.bicycle.front_bumper`,
    :func:`latcosim.vehicle.bicycle.sumo_angle`), into ``out`` (3, n)."""
    for j in range(state.shape[0]):
        psi = state[j, 2]
        out[0, j] = state[j, 0] + to_front * math.cos(psi)
        out[1, j] = state[j, 1] + to_front * math.sin(psi)
        out[2, j] = _mod(90.0 - psi * (180.0 / math.pi), 360.0)


def divergence(state, e_heading, vx, ramp, half_pi, lateral_limit, rate_limit):
    """The checks of :meth:`latcosim.cosim.group.Group._check` in one pass: ``(sound, fast)``,
    ``sound`` false when a state is not finite, ``|e_heading| > half_pi`` or
    ``|r| max(vx, 3) > lateral_limit``; ``fast`` when some ``|ramp| > rate_limit``."""
    total = 0.0
    sound = True
    fast = False
    for j in range(vx.size):
        for c in range(5):
            total += state[j, c]
        if not abs(e_heading[j]) <= half_pi:
            sound = False
        if not abs(state[j, 4]) * max(vx[j], 3.0) <= lateral_limit:
            sound = False
        if abs(ramp[j]) > rate_limit:
            fast = True
    return sound and math.isfinite(total), fast


def substeps_for(vx, dt, vehicle, v_min):
    """:func:`latcosim.vehicle.bicycle.substeps` (RK4 sub-steps keeping ``|lambda| dt`` of the tyre
    dynamics below 0.5) and the slowest speed [m/s] (``v_min`` without vehicles)."""
    slowest = vx[0] if vx.size else v_min
    for j in range(1, vx.size):
        slowest = min(slowest, vx[j])
    a, b, cf, cr, m, iz = vehicle[0], vehicle[1], vehicle[2], vehicle[3], vehicle[4], vehicle[5]
    v = max(slowest, v_min)
    rate = max((cf + cr) / (m * v), (a * a * cf + b * b * cr) / (iz * v))
    return max(1, math.ceil(rate * dt / 0.5)), slowest


def advance(state, obs, wanted, previous, has_previous, vx, dt, vehicle, limits, off_road,
            new, out, wide):
    """Steps 3-4 of the loop for the paper's model in one call: the steering hold
    (:func:`steer_hold`), the RK4 step (:func:`bicycle_step`), the checks
    (:func:`divergence`) and the new poses (:func:`poses`). ``limits``: max_steer [rad],
    the off-road distance [m], the wide distance [m], C.G. to front bumper [m], v_min
    [m/s], half_pi, the lateral-acceleration limit [m/s^2], the steering-rate limit
    [rad/s]; ``off_road`` (rows of ``state``) is updated from ``|e_lat|`` of the packed
    observation ``obs``; ``wanted``: the control law's steering [rad]. Into ``new`` the new
    state (n, 5), into the rows of ``out`` (5, n) the steering [rad], its rate [rad/s] and
    the poses (x, y [m], SUMO angle [deg]), into ``wide`` whether a vehicle is farther off
    the path than the wide distance. Returns ``(sound, fast, slowest)``."""
    max_steer, off_road_distance, wide_distance = limits[0], limits[1], limits[2]
    e_lat, e_heading = obs[OBS_E_LAT], obs[OBS_E_HEADING]
    steer, ramp = out[0], out[1]
    steer_hold_into(wanted, previous, has_previous, max_steer, dt, steer, ramp)
    for j in range(vx.size):
        distance = abs(e_lat[j])
        if distance > off_road_distance:
            off_road[j] = True
        wide[j] = distance > wide_distance
    substeps, slowest = substeps_for(vx, dt, vehicle, limits[4])
    bicycle_step_into(state, steer, ramp, vx, substeps, dt / substeps, limits[4], vehicle, new)
    sound, fast = divergence(new, e_heading, vx, ramp, limits[5], limits[6], limits[7])
    poses_into(new, limits[3], out[2:])
    return sound, fast, slowest


def route_match(l, to_front, step, closed, junctions, wide, exits, vx, sumo_step, length,
                approach, out):
    """:meth:`latcosim.cosim.group.Group.on_route`: into ``out``, whether each vehicle's front
    bumper (``to_front`` [m] ahead of its C.G. at arc length ``l`` [m]) is in the junction
    map (samples ``step`` [m] apart, wrapping on a circuit, clipped on an open path), the
    vehicle is ``wide`` (an empty ``wide``: none is), or the front bumper of the pose being
    written (``vx`` [m/s] times ``sumo_step`` [s] further on; an empty ``vx``: not) lies
    within ``approach`` [m] before the next of the node ``exits`` [m] (sorted; on a circuit
    of ``length`` [m] the first exit of the next lap follows the last)."""
    n = junctions.size
    m = exits.size
    for j in range(l.size):
        k = math.floor((l[j] + to_front) / step)
        if closed:
            k = _floor_div(k, n)[1]
        else:
            k = min(max(k, 0), n - 1)
        out[j] = junctions[k] or (wide.size > 0 and wide[j])
        if m:
            front = l[j] + to_front
            if vx.size:
                front = front + vx[j] * sumo_step
            if closed:
                front = _mod(front, length)
            i = 0                       # np.searchsorted(exits, front, side="right")
            while i < m and exits[i] <= front:
                i += 1
            ahead = exits[i] if i < m else (exits[0] + length if closed else math.inf)
            if ahead - front <= approach:
                out[j] = True


def speed_cap(l, length, profile_l, profile_cap, base, sent, change, cap, changed):
    """:meth:`latcosim.cosim.speed_cap.SpeedCap.apply` without SUMO: into ``cap`` the cap [m/s]
    at arc lengths ``l`` [m] (the ``profile_l, profile_cap`` interpolated as ``np.interp``
    does, ``l`` wrapped on a circuit of ``length`` [m], 0 for an open path), limited to each
    vehicle's own maximum ``base`` [m/s]; into ``changed`` whether it moved more than
    ``change`` [m/s] from ``sent`` (what SUMO was last told) or reached ``base`` again;
    ``sent`` takes the changed caps. Returns the number changed."""
    wrapped = np.empty(l.size)
    for j in range(l.size):
        wrapped[j] = _mod(l[j], length) if length else l[j]
    at = np.interp(wrapped, profile_l, profile_cap)
    count = 0
    for j in range(l.size):
        a, b = at[j], base[j]
        c = min(b, a)                       # np.minimum: NaN if either is NaN
        if math.isnan(a) or math.isnan(b):
            c = math.nan
        cap[j] = c
        moved = abs(c - sent[j]) > change or (c == b and sent[j] != b)
        changed[j] = moved
        if moved:
            sent[j] = c
            count += 1
    return count


def pair_contacts(cx, cy, c, s, length, width, limit, depth):
    """The overlaps of one group's bodies with each other (centres ``cx, cy`` [m], headings
    as ``c, s`` = cos, sin, one ``length`` and ``width`` [m]): for each pair ``(i, j)``,
    ``i < j``, in the order of ``np.triu_indices``, into ``depth`` the penetration depth
    [m] of :func:`latcosim.vehicle.rectangles.overlap_depth` (the same arithmetic) if the centres
    are nearer than ``limit`` [m], else -inf. Returns the number of pairs that overlap."""
    hl, hw = 0.5 * length, 0.5 * width
    n, p, count = cx.size, 0, 0
    for i in range(n):
        for j in range(i + 1, n):
            dx, dy = cx[j] - cx[i], cy[j] - cy[i]
            if not math.hypot(dx, dy) < limit:
                depth[p] = -math.inf
                p += 1
                continue
            ca, sa, cb, sb = c[i], s[i], c[j], s[j]
            best = math.inf
            for axis in range(4):
                if axis == 0:
                    ux, uy = ca, sa
                elif axis == 1:
                    ux, uy = -sa, ca
                elif axis == 2:
                    ux, uy = cb, sb
                else:
                    ux, uy = -sb, cb
                ra = hl * abs(ux * ca + uy * sa) + hw * abs(-ux * sa + uy * ca)
                rb = hl * abs(ux * cb + uy * sb) + hw * abs(-ux * sb + uy * cb)
                gap = ra + rb - abs(ux * dx + uy * dy)
                if axis == 0 or math.isnan(gap) or gap < best:     # np.minimum
                    best = gap
                if math.isnan(best):
                    break
            depth[p] = best
            if best > 0.0:
                count += 1
            p += 1
    return count


KERNELS = (
    "_interpolate_one", "interpolate_path", "_project_one", "project_path",
    "track", "append_rows", "receive_messages", "lfp_steer",
    "lfp_steer_send",
    "send_messages", "record_poses", "project_recorded", "ff_steer", "bicycle_step",
    "bicycle_step_into", "steer_hold", "steer_hold_into", "poses", "poses_into", "divergence",
    "substeps_for", "advance", "route_match", "pair_contacts", "speed_cap",
)
"""The functions compiled with ``njit(cache=True)``; a new kernel must be named here (a unit
test fails on a function of this module that is neither compiled nor Python-only)."""

INLINED = ("_mod", "wrap", "_floor_div", "_rates", "_feedback", "_k_ff", "_clip_sample",
           "_segment_d2")
"""Scalar helpers compiled with ``njit(cache=True, inline="always")`` (inlined into the
kernels that call them)."""

PYTHON_ONLY = ()
"""The functions of this module that stay Python (none: the warm-up of ``latcosim bench``
runs a whole step, so it lives in :mod:`latcosim.studies.bench`)."""

for _name in KERNELS + INLINED:
    _kernel = globals()[_name]
    if not numba.config.DISABLE_JIT:
        # A wrapper cannot be compiled: mutmut's copy of this module wraps each function in
        # a trampoline (functools.wraps), whose mutants only run without the JIT anyway.
        _kernel = inspect.unwrap(_kernel)
    globals()[_name] = njit(cache=True, **({"inline": "always"} if _name in INLINED else {}))(
        _kernel)
del _name, _kernel
