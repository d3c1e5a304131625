"""A range sensor on the platform, standing in for the paper's laser rangefinder.

Every ``period`` it asks the scene graph for the signed distance between the
platform's collision geometry and each obstacle, and reports the closest one
within range: its distance d and its incidence angle alpha (paper Fig. 5).
"""



import numpy as np
from pydrake.common.value import AbstractValue
from pydrake.geometry import QueryObject
from pydrake.systems.framework import BasicVector, LeafSystem

from drake_mm.common.errors import check_finite
from drake_mm.schema import RangeSensorParams


def incidence_angle(p_obstacle_world, x, y, psi) -> float:
    """Incidence angle alpha of an obstacle point seen from the platform.

    alpha is the angle from the platform's heading to the direction of the
    obstacle point, measured clockwise (positive when the obstacle is on the
    right).  With this sign eq. (11) turns the platform away from the obstacle
    (omega_obs > 0, a left turn, for an obstacle on the right), and an obstacle
    dead ahead (alpha = 0, sign(0) = 1) is passed keeping it on the right.
    """
    dx = p_obstacle_world[0] - x
    dy = p_obstacle_world[1] - y
    c, s = np.cos(psi), np.sin(psi)
    forward = c * dx + s * dy
    left = -s * dx + c * dy
    return float(-np.arctan2(left, forward))


class RangeSensor(LeafSystem):
    """Distance and incidence angle of the closest obstacle (eqs. 10-11 inputs).

    Input ports
    -----------
    query : the scene graph's QueryObject.
    q : (3 + na,) robot configuration (for the platform pose).

    Output ports
    ------------
    d : (1,) distance (m) from the platform's collision geometry to the closest
        obstacle within range, ``inf`` when none is.
    alpha : (1,) incidence angle (rad) of that obstacle's closest point, see
        :func:`incidence_angle`; 0 when none is in range.
    """

    def __init__(self, platform_geometry_ids, obstacle_ids, params: RangeSensorParams,
                 appear_times=None, nq: int = 6):
        super().__init__()
        assert params.max_range > 0 and params.period > 0, params
        self._platform = list(platform_geometry_ids)
        self._obstacles = list(obstacle_ids)
        self._appear = (np.zeros(len(self._obstacles)) if appear_times is None
                        else np.asarray(appear_times, dtype=float))
        self._range = float(params.max_range)
        self._query = self.DeclareAbstractInputPort(
            "query", AbstractValue.Make(QueryObject()))
        self._q = self.DeclareVectorInputPort("q", nq)
        self._state = self.DeclareDiscreteState(np.array([np.inf, 0.0]))
        self.DeclarePeriodicDiscreteUpdateEvent(params.period, 0.0, self._Update)
        self.DeclareInitializationDiscreteUpdateEvent(self._Update)  # first scan at t = 0
        deps = {self.discrete_state_ticket(self._state)}
        self.DeclareVectorOutputPort("d", 1, self._CalcD, prerequisites_of_calc=deps)
        self.DeclareVectorOutputPort("alpha", 1, self._CalcAlpha, prerequisites_of_calc=deps)

    def measure(self, query_object, q, t):
        """(d, alpha) of the closest visible obstacle within range."""
        best_d, best_alpha = np.inf, 0.0
        for gid, t_appear in zip(self._obstacles, self._appear):
            if t < t_appear:
                continue
            for pid in self._platform:
                res = query_object.ComputeSignedDistancePairClosestPoints(pid, gid)
                d = res.distance
                if d < best_d and d <= self._range:
                    X_WB = query_object.GetPoseInWorld(res.id_B)
                    p_obs = X_WB @ res.p_BCb if res.id_B == gid else (
                        query_object.GetPoseInWorld(res.id_A) @ res.p_ACa)
                    best_d = max(d, 0.0)
                    best_alpha = incidence_angle(p_obs, q[0], q[1], q[2])
        return best_d, best_alpha

    def _Update(self, context, discrete_state):
        q = self._q.Eval(context)
        if not np.isfinite(q).all():
            check_finite(self.get_name(), "q", q, context.get_time())
        d, alpha = self.measure(self._query.Eval(context), q, context.get_time())
        discrete_state.get_mutable_vector(self._state).SetFromVector([d, alpha])

    def _CalcD(self, context, output: BasicVector):
        output.SetFromVector([context.get_discrete_state(self._state).get_value()[0]])

    def _CalcAlpha(self, context, output: BasicVector):
        output.SetFromVector([context.get_discrete_state(self._state).get_value()[1]])
