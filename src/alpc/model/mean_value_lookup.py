"""Reading the mean-value convertor's packed map (:meth:`alpc.models.mean_value_map.ConvertorMap.packed`):
the cycle-averaged delivery and air flow at a supply and a delivery pressure, and the stall
pressure at a supply pressure. Shape-preserving cubics in both directions, so the flows and
their slopes are continuous and CVODE's Newton iteration sees no kinks inside the map."""
import numpy as np

from numba import njit


@njit(cache=True)
def _hermite(x0, x1, y0, y1, d0, d1, x):
    """The cubic through (x0, y0) and (x1, y1) with slopes d0 and d1, at x."""
    h = x1 - x0
    t = (x - x0) / h
    t2 = t * t
    t3 = t2 * t
    return (2.0 * t3 - 3.0 * t2 + 1.0) * y0 + (t3 - 2.0 * t2 + t) * h * d0 + (3.0 * t2 - 2.0 * t3) * y1 \
        + (t3 - t2) * h * d1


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
    """The row's value at normalised delivery pressure ``s`` in column ``col`` (:func:`_column`):
    the shape-preserving cubic between columns, the first column's value below, the last's above."""
    base = row * ns
    if col >= ns - 1:
        return table[base + ns - 1]
    if col < 0:
        return table[base]
    hi = col + 1
    return _hermite(grid[col], grid[hi], table[base + col], table[base + hi], slopes[base + col], slopes[base + hi],
                    s)


@njit(cache=True)
def _secant_mean(x0, x1, x2, y0, y1, y2):
    """The shape-preserving slope at x1 from its neighbours (``_row_value``'s rule across rows)."""
    d0, d1 = (y1 - y0) / (x1 - x0), (y2 - y1) / (x2 - x1)
    if d0 * d1 <= 0.0:
        return 0.0
    h0, h1 = x1 - x0, x2 - x1
    w1, w2 = 2.0 * h1 + h0, h1 + 2.0 * h0
    return (w1 + w2) / (w1 / d0 + w2 / d1)


@njit(cache=True)
def _across_rows(table, slopes, rows, nr, lo, s, col, grid, ns, p):
    """The table at supply pressure ``p`` between rows lo and lo + 1, each row read at ``s``: the
    shape-preserving cubic across the rows (slopes from the neighbouring rows), so the map's slope
    in supply pressure is continuous too."""
    hi = lo + 1
    y_lo = _row_value(table, slopes, lo, s, col, grid, ns)
    y_hi = _row_value(table, slopes, hi, s, col, grid, ns)
    secant = (y_hi - y_lo) / (rows[hi] - rows[lo])
    if lo > 0:
        d_lo = _secant_mean(rows[lo - 1], rows[lo], rows[hi], _row_value(table, slopes, lo - 1, s, col, grid, ns), y_lo,
                            y_hi)
    else:
        d_lo = secant
    if hi < nr - 1:
        d_hi = _secant_mean(rows[lo], rows[hi], rows[hi + 1], y_lo, y_hi,
                            _row_value(table, slopes, hi + 1, s, col, grid, ns))
    else:
        d_hi = secant
    return _hermite(rows[lo], rows[hi], y_lo, y_hi, d_lo, d_hi, p)


@njit(cache=True)
def _map_read(p_supply, p_delivery, M, with_air):
    """:func:`map_lookup`, the air flow only ``with_air`` (else 0)."""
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
        q = _row_value(flow, d_flow, nr - 1, s, col, grid, ns)
        return q, q * _row_value(air, d_air, nr - 1, s, col, grid, ns) if with_air else 0.0
    lo = 0
    while rows[lo + 1] < p_supply:
        lo += 1
    w = (p_supply - rows[lo]) / (rows[lo + 1] - rows[lo])
    s = p_delivery / ((1.0 - w) * stall[lo] + w * stall[lo + 1])
    if s >= grid[ns - 1]:
        return 0.0, 0.0
    col = _column(s, grid, ns)
    q = max(0.0, _across_rows(flow, d_flow, rows, nr, lo, s, col, grid, ns, p_supply))
    if not with_air:
        return q, 0.0
    return q, q * _across_rows(air, d_air, rows, nr, lo, s, col, grid, ns, p_supply)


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
    """The delivered oil flow [m^3/s] of :func:`map_lookup` alone."""
    return _map_read(p_supply, p_delivery, M, False)[0]


@njit(cache=True)
def stall_pressure(p_supply, M):
    """[Pa gauge] the delivery pressure at which the map's delivery ends, at supply pressure
    ``p_supply`` [Pa gauge]: the rows' stall pressures linear between the bracketing rows (as
    :func:`map_lookup` scales them), times the last column's s."""
    nr, ns = int(M[0]), int(M[1])
    rows = M[4:4 + nr]
    stall = M[4 + nr:4 + 2 * nr]
    end = M[4 + 2 * nr + ns - 1]
    if p_supply <= rows[0]:
        return stall[0] * end
    if p_supply >= rows[nr - 1]:
        return stall[nr - 1] * end
    lo = 0
    while rows[lo + 1] < p_supply:
        lo += 1
    w = (p_supply - rows[lo]) / (rows[lo + 1] - rows[lo])
    return ((1.0 - w) * stall[lo] + w * stall[lo + 1]) * end
