"""The structured Newton solver's numbers (:mod:`alpc.solver.structured`), declared without numba
so that the Python side (:mod:`alpc.solver.integrate`) and the compiled side agree.

The running integrals ride along in CVODE's vector after the states, and nothing depends on
them: the Jacobian's columns of the integrals are zero, so CVODE's Newton matrix ``I - gamma J``
is block lower-triangular::

        [ I - gamma J_ss    0 ]     s: the states (coupled), q: the integrals
        [   - gamma J_qs    I ]

so ``M x = b`` is solved as ``(I - gamma J_ss) x_s = b_s`` (LU with partial pivoting of the
states' block only), then ``x_q = b_q + gamma J_qs x_s``: the exact Newton step of CVODE's dense
solver, so linear invariants (a tank's air mass plus the regulator's integral) are kept to
round-off as before. Only the states' columns of ``J`` are computed, by CVODE's own difference
quotients (cvLsDenseDQJac: the same increments), several columns at once where the rows they
reach are disjoint (a column colouring of the sparsity, which the solver learns from complete
evaluations: any response outside the known sparsity makes it evaluate every column).

Everything lives in one SUNDIALS dense matrix used as a plain block of doubles (its
``SUNDenseMatrix_Data``): a header, then the blocks of :func:`offsets`.
"""

H_N = 0          # n, the length of CVODE's vector (states, then integrals)
H_NC = 1         # n_s, the leading states whose Jacobian columns are computed
H_EVALS = 2      # right-hand-side evaluations for Jacobians since the solver last read them
H_MEM = 3        # CVODE's memory (its address, as the bits of an int64)
H_STEP = 4       # scratch for CVodeGetCurrentStep
H_COLORS = 5     # colours of the current colouring (0: none yet)
H_FULL = 6       # 1 while the current Jacobian is evaluated column by column
H_UNTIL_FULL = 7  # Jacobian evaluations left before the next complete one
H_INTERVAL = 8   # Jacobian evaluations between complete ones (doubles while the sparsity holds)
H_MISSED = 9     # 1 if a grouped evaluation saw a response outside the known sparsity
H_CHANGED = 10   # 1 if a complete evaluation found new non-zeros
H_FULL_EVALS = 11  # complete Jacobian evaluations so far (for tests and the docs)
H_QNNZ = 12      # entries of the integrals' rows known to be non-zero (the solve's list)
HEADER = 16      # the blocks start here

FIRST_INTERVAL = 4   # complete evaluations at first every this many Jacobians ...
MAX_INTERVAL = 64    # ... doubling up to this while the sparsity does not change


def offsets(n: int, n_coupled: int) -> dict[str, int]:
    """Flat offsets (in doubles) of the blocks, the first three n x n_s column-major (leading
    dimension n): ``matrix`` (M's states' columns; the LU factors in its top n_s rows after a
    set-up), ``jacobian`` (the saved J's states' columns), ``pattern`` (1 where a non-zero was
    seen); then ``pivots``, ``increments``, ``colors`` (each column's colour) and ``saved`` (the
    states perturbed), n_s each; ``nonzeros`` (row, column) pairs of the integrals' rows known to
    be non-zero, the only entries the solve multiplies there; ``size`` the doubles in all."""
    nc = n_coupled
    blocks = {"matrix": n * nc, "jacobian": n * nc, "pattern": n * nc, "pivots": nc, "increments": nc,
              "colors": nc, "saved": nc, "nonzeros": 2 * (n - nc) * nc}
    found, at = {}, HEADER
    for name, size in blocks.items():
        found[name] = at
        at += size
    found["size"] = at
    return found


def columns(n: int, n_coupled: int) -> int:
    """Columns of an ``n``-row dense matrix that holds the whole block."""
    return -(-offsets(n, n_coupled)["size"] // n)
