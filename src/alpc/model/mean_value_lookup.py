"""Reading the mean-value convertor's packed map (:meth:`alpc.models.mean_value_map.ConvertorMap.packed`):
the cycle-averaged delivery and air flow at a supply and a delivery pressure, and the stall
pressure at a supply pressure. Shape-preserving cubics in both directions, so the flows and
their slopes are continuous and CVODE's Newton iteration sees no kinks inside the map."""
import numpy as np

from numba import njit


@njit(cache=True)
def _hermite(x0, x1, y0, y1, d0, d1, x, dy0, dy1, dd0, dd1):
    """The cubic through (x0, y0) and (x1, y1) with slopes d0 and d1, at x: (value, slope in x,
    and its derivative along a parameter that moves y0, y1, d0, d1 at rates dy0, dy1, dd0, dd1)."""
    h = x1 - x0
    t = (x - x0) / h
    t2 = t * t
    t3 = t2 * t
    a, b, c, d = 2.0 * t3 - 3.0 * t2 + 1.0, (t3 - 2.0 * t2 + t) * h, 3.0 * t2 - 2.0 * t3, (t3 - t2) * h
    slope = ((6.0 * t2 - 6.0 * t) * (y0 - y1) / h + (3.0 * t2 - 4.0 * t + 1.0) * d0 + (3.0 * t2 - 2.0 * t) * d1)
    return a * y0 + b * d0 + c * y1 + d * d1, slope, a * dy0 + b * dd0 + c * dy1 + d * dd1


@njit(cache=True)
def _column(s, grid, ns):
    """The column lo with grid[lo] <= s < grid[lo + 1]; -1 at or below the first column, ns - 1 at
    or above the last (every row shares the columns, so one search serves them all)."""
    if s >= grid[ns - 1]:
        return ns - 1
    if s <= grid[0]:
        return -1
    return np.searchsorted(grid[:ns], s, side="right") - 1


@njit(cache=True)
def _row_value(table, slopes, row, s, col, grid, ns):
    """(value, slope in s) of the row at normalised delivery pressure ``s`` in column ``col``
    (:func:`_column`): the shape-preserving cubic between columns, the first column's value below,
    the last's above."""
    base = row * ns
    if col >= ns - 1:
        return table[base + ns - 1], 0.0
    if col < 0:
        return table[base], 0.0
    hi = col + 1
    value, slope, _ = _hermite(grid[col], grid[hi], table[base + col], table[base + hi], slopes[base + col],
                               slopes[base + hi], s, 0.0, 0.0, 0.0, 0.0)
    return value, slope


@njit(cache=True)
def _secant_mean(x0, x1, x2, y0, y1, y2, dy0, dy1, dy2, want_rate):
    """The shape-preserving slope at x1 from its neighbours (``_row_value``'s rule across rows),
    and (``want_rate``, else 0) its rate when y0, y1, y2 move at rates dy0, dy1, dy2."""
    h0, h1 = x1 - x0, x2 - x1
    d0, d1 = (y1 - y0) / h0, (y2 - y1) / h1
    if d0 * d1 <= 0.0:
        return 0.0, 0.0
    w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
    den = w1 / d0 + w2 / d1
    if not want_rate:
        return (w1 + w2) / den, 0.0
    rate = (w1 + w2) * (w1 * (dy1 - dy0) / h0 / (d0 * d0) + w2 * (dy2 - dy1) / h1 / (d1 * d1)) / (den * den)
    return (w1 + w2) / den, rate


@njit(cache=True)
def _across_rows(table, slopes, rows, nr, lo, s, col, grid, ns, p, want_slope):
    """(value, slope in s if ``want_slope``) of the table at supply pressure ``p`` between rows lo and lo + 1, each
    row read at ``s``: the shape-preserving cubic across the rows (slopes from the neighbouring
    rows), so the map's slope in supply pressure is continuous too."""
    hi = lo + 1
    y_lo, s_lo = _row_value(table, slopes, lo, s, col, grid, ns)
    y_hi, s_hi = _row_value(table, slopes, hi, s, col, grid, ns)
    h = rows[hi] - rows[lo]
    d_lo, r_lo = (y_hi - y_lo) / h, (s_hi - s_lo) / h  # the secant at an end row
    d_hi, r_hi = d_lo, r_lo
    if lo > 0:
        y_0, s_0 = _row_value(table, slopes, lo - 1, s, col, grid, ns)
        d_lo, r_lo = _secant_mean(rows[lo - 1], rows[lo], rows[hi], y_0, y_lo, y_hi, s_0, s_lo, s_hi, want_slope)
    if hi < nr - 1:
        y_3, s_3 = _row_value(table, slopes, hi + 1, s, col, grid, ns)
        d_hi, r_hi = _secant_mean(rows[lo], rows[hi], rows[hi + 1], y_lo, y_hi, y_3, s_lo, s_hi, s_3, want_slope)
    value, _, rate = _hermite(rows[lo], rows[hi], y_lo, y_hi, d_lo, d_hi, p, s_lo, s_hi, r_lo, r_hi)
    return value, rate


@njit(cache=True)
def _map_read(p_supply, p_delivery, M, with_air):
    """(flow, air mass flow) of :func:`map_lookup` ``with_air``, else (flow, its slope in
    p_delivery) (the line's balance needs the one, the supply line the other)."""
    nr, ns = int(M[0]), int(M[1])
    rows = M[4:4 + nr]
    stall = M[4 + nr:4 + 2 * nr]
    grid = M[4 + 2 * nr:4 + 2 * nr + ns]
    o = 4 + 2 * nr + ns
    n = nr * ns
    flow, air, d_flow, d_air = M[o:o + n], M[o + n:o + 2 * n], M[o + 2 * n:o + 3 * n], M[o + 3 * n:o + 4 * n]
    if p_supply <= rows[0]:
        return 0.0, 0.0
    if p_supply >= rows[nr - 1]:
        s = p_delivery / stall[nr - 1]
        col = _column(s, grid, ns)
        q, slope = _row_value(flow, d_flow, nr - 1, s, col, grid, ns)
        if with_air:
            return q, q * _row_value(air, d_air, nr - 1, s, col, grid, ns)[0]
        return q, slope / stall[nr - 1]
    lo = 0
    while rows[lo + 1] < p_supply:
        lo += 1
    w = (p_supply - rows[lo]) / (rows[lo + 1] - rows[lo])
    stall_here = (1.0 - w) * stall[lo] + w * stall[lo + 1]
    s = p_delivery / stall_here
    if s >= grid[ns - 1]:
        return 0.0, 0.0
    col = _column(s, grid, ns)
    q, slope = _across_rows(flow, d_flow, rows, nr, lo, s, col, grid, ns, p_supply, not with_air)
    if q <= 0.0:
        return 0.0, 0.0
    if with_air:
        return q, q * _across_rows(air, d_air, rows, nr, lo, s, col, grid, ns, p_supply, False)[0]
    return q, slope / stall_here


@njit(cache=True)
def map_lookup(p_supply, p_delivery, M):
    """(delivered oil flow [m^3/s], air mass flow [kg/s] at the map's supply temperature: the flow
    times the air per oil volume) at supply pressure ``p_supply`` and delivery pressure
    ``p_delivery`` [Pa gauge], from the packed map ``M`` (ConvertorMap.packed): the stall pressure
    linear between the bracketing rows in supply pressure, the rows read at s = p_u / p_u,stall
    and joined by a shape-preserving cubic in supply pressure; zero below the first (zero-flow)
    row, the last row above."""
    return _map_read(p_supply, p_delivery, M, True)


@njit(cache=True)
def map_delivery(p_supply, p_delivery, M):
    """(delivered oil flow [m^3/s] of :func:`map_lookup`, its slope in ``p_delivery`` [m^3/(s Pa)])."""
    return _map_read(p_supply, p_delivery, M, False)


@njit(cache=True)
def stall_pressure(p_supply, M):
    """[Pa gauge] the delivery pressure at which the map's delivery ends, at supply pressure
    ``p_supply`` [Pa gauge]: the rows' stall pressures (their s = 1 column, no flow in any row by
    construction) linear between the bracketing rows, as :func:`map_lookup` scales them."""
    nr = int(M[0])
    rows = M[4:4 + nr]
    stall = M[4 + nr:4 + 2 * nr]
    if p_supply <= rows[0]:
        return stall[0]
    if p_supply >= rows[nr - 1]:
        return stall[nr - 1]
    lo = 0
    while rows[lo + 1] < p_supply:
        lo += 1
    w = (p_supply - rows[lo]) / (rows[lo + 1] - rows[lo])
    return (1.0 - w) * stall[lo] + w * stall[lo + 1]
