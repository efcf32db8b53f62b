"""The lumped tether's RK4 stability limit (:class:`LumpedStability`, mixed into
:class:`tether_env.physics.lumped.LumpedModel`): the linearised axial chain's stiffest mode in the
shapes the reel can reach, with and without the viscous damping, and the default step."""

from __future__ import annotations

import math

import numpy as np

from tether_env.physics.lumped_layout import MERGE_FRACTION, SCHEME_VERLET, SPLIT_FRACTION

#: RK4's stability limit on the imaginary axis: |lambda dt| <= 2 sqrt(2).
RK4_IMAG_LIMIT = 2.0 * math.sqrt(2.0)
#: velocity Verlet's stability limit for an undamped oscillator: omega dt < 2.
VERLET_LIMIT = 2.0


class LumpedStability:
    """The step-size methods of the lumped model (they read the model's ``p``, ``scenario``, ``n``,
    ``n_max`` and the cache ``_dt_limits``)."""

    @property
    def dt_stability_s(self) -> float:
        """Stability limit of the linearized axial chain in its stiffest reachable shape, s: RK4's
        (below), or velocity Verlet's ``2 / omega_max`` with ``integrator.method: verlet``.

        Undamped (the default): ``2 sqrt(2) / omega_max`` with ``omega_max^2`` the largest
        eigenvalue of ``M^-1/2 K M^-1/2``, K the free-free tridiagonal stiffness of the springs
        ``EA / L_j`` and M the bead masses (the highest mode is about ``2 sqrt(k / m_bead)``).

        With viscous damping the eigenvalues ``lambda`` of ``[[0, I], [-M^-1 K, -M^-1 C]]`` (C the
        dashpots' tridiagonal matrix) leave the imaginary axis, and the limit is the largest step
        that keeps every ``lambda dt`` inside RK4's stability region ``|R(z)| <= 1``: damping
        ratios above about 0.6 make the highest mode overdamped and lower the limit (by ~3.7x at
        ratio 1).

        The reel: if the deployer can move at all (``L_min < L`` or ``L_total > L``), the
        orbiter-side segment can become as short as the band allows (``0.5 l_s``, or ``L_min`` for a
        single remaining segment), a stiff spring on a light bead; the limit is the smallest over
        those shapes, at the start, the smallest and the largest bead count (about 7 % below the
        uniform chain's for the paper's 30 masses).
        """
        return self._limits()[1]

    @property
    def dt_stability_initial_s(self) -> float:
        """RK4 stability limit of the chain as built (uniform segments, ``n`` beads), s."""
        return self._limits()[0]

    def _limits(self) -> tuple[float, float]:
        if self._dt_limits is None:
            lims = [self._stability_limit(rest, mass) for rest, mass in self._worst_shapes()]
            self._dt_limits = (lims[0], min(lims))
        return self._dt_limits

    def _shape(self, n, length_deployed):
        """A state holding only a bead count and a deployed length (enough for the masses and
        rest lengths)."""
        y = np.zeros(self.n_state)
        y[self._ix["N"]] = n
        y[self._ix["L_d"]] = length_deployed
        return y

    def _worst_shapes(self):
        """(rest lengths, bead masses) of the chains whose stability limits bound the run's."""
        p, dp = self.p, self.dp
        ls = p.seg_len
        shortest = MERGE_FRACTION * ls
        shapes = [self._shape(p.n0, p.length0)]
        if dp.min_length_m < p.length0 or dp.total_length_m > p.length0:
            # the last segment as short as the band allows, at the fewest beads (with an inner
            # segment) the reel's range reaches, at the start and at the most
            n_min = max(3, int((dp.min_length_m - shortest) // ls) + 2)
            for n in sorted({min(n_min, p.n0), p.n0, p.n_max}):
                shapes.append(self._shape(n, (n - 2) * ls + shortest))
            if dp.min_length_m < SPLIT_FRACTION * ls:  # down to a single segment of length L_min
                shapes.append(self._shape(2, dp.min_length_m))
        return [(self.rest_lengths(y), self.masses(y)) for y in shapes]

    def _stability_limit(self, rest, mass) -> float:
        n = mass.shape[0]
        idx = np.arange(n - 1)

        def chain(weights):
            A = np.zeros((n, n))
            A[idx, idx] += weights
            A[idx + 1, idx + 1] += weights
            A[idx, idx + 1] -= weights
            A[idx + 1, idx] -= weights
            return A

        K = chain(self.p.ea / rest)
        s = 1.0 / np.sqrt(mass)
        w2 = np.linalg.eigvalsh(s[:, None] * K * s[None, :])
        if self.p.scheme == SCHEME_VERLET:  # omega dt < 2 (undamped only: LumpedModel refuses damping)
            return VERLET_LIMIT / math.sqrt(float(w2.max()))
        undamped = RK4_IMAG_LIMIT / math.sqrt(float(w2.max()))
        if self.p.damping_c == 0.0:
            return undamped
        # The free-free chain's rigid-body translation (a double zero eigenvalue: position and
        # velocity) is removed exactly rather than by a cut-off on |lambda|: in the segment
        # extensions u = D x (D the (n-1, n) difference matrix) the chain M x'' = -D^T W D x
        # - D^T C_w D x' becomes u'' = -B (W u + C_w u'), B = D M^-1 D^T (positive definite), whose
        # 2 (n - 1) eigenvalues are exactly the chain's non-zero ones. (A numerically split zero
        # pair, ~ +-sqrt(eps), with a positive real part would otherwise bound the step at ~1e-5 s.)
        D = np.zeros((n - 1, n))
        D[idx, idx] = -1.0
        D[idx, idx + 1] = 1.0
        B = (D / mass[None, :]) @ D.T
        m1 = n - 1
        A = np.zeros((2 * m1, 2 * m1))
        A[:m1, m1:] = np.eye(m1)
        A[m1:, :m1] = -B * (self.p.ea / rest)[None, :]
        A[m1:, m1:] = -B * self.p.damping_c
        lam = np.linalg.eigvals(A)

        def stable(h):
            z = lam * h
            return np.abs(1.0 + z * (1.0 + z * (0.5 + z * (1.0 / 6.0 + z / 24.0)))) <= 1.0 + 1e-12

        lo, hi = 0.0, 4.0 / float(np.abs(lam).max())  # RK4's region lies within |z| < 3
        for _ in range(100):  # bisection on the first loss of stability along each ray
            mid = 0.5 * (lo + hi)
            if np.all(stable(mid)):
                lo = mid
            else:
                hi = mid
        return min(lo, undamped)

    def default_dt(self) -> float:
        """``integrator.step_fraction`` x the stability limit of the chain as built
        (:attr:`dt_stability_initial_s`), never above the worst-case limit :attr:`dt_stability_s`
        of the shapes the reel can reach, and capped by ``integrator.max_dt_s`` (an accuracy cap
        through the drag pulse; it binds only for very coarse chains).

        The fraction applies to the chain as built, not to the worst case, so that a passive run's
        step (and its result, bit for bit) does not depend on the deployer's range; the worst case
        still bounds it, so every reachable shape stays stable."""
        ig = self.scenario.integrator
        dt = min(ig.step_fraction * self.dt_stability_initial_s, self.dt_stability_s)
        return min(dt, ig.max_dt_s)
