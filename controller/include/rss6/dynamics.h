/* rss6 controller core: inverse dynamics on the spanning tree.
 *
 * Bodies: the platform (hung from the ground by prismatic x, y, z and revolute yaw, pitch,
 * roll axes, so tau[0:6] is the generalised force conjugate to yd); per leg the crank (revolute
 * theta1 about -y_m, plus the reflected rotor inertia), a massless intermediate body (theta2
 * about -y_m) and the rod fixed to the universal joint's outer frame (theta3). The rod's idle
 * spin is not a coordinate: its axial inertia is kept as if the rod turned with that frame.
 * tau is the torque each joint applies to its child body (for the cranks: the motor's drive
 * torque on its crank, docs/conventions.md).
 */
#ifndef RSS6_DYNAMICS_H
#define RSS6_DYNAMICS_H

#include "rss6/model.h"

/* tau = ID(q, qd, qdd) by recursive Newton-Euler (24 each), gravity included. */
rss6_status rss6_rnea(const rss6_model *model, rss6_data *data, const double q[24],
                      const double qd[24], const double qdd[24], double tau_out[24]);

/* Actuator torques without external load: u = G_u^{-T} G^T tau_ID at (y, yd, ydd).
 * Writes the scaled G_u condition to *cond_out (may be NULL), also on RSS6_ERR_SINGULAR
 * (then u_out is untouched). Joint limits are not checked. */
rss6_status rss6_expected_torques(const rss6_model *model, rss6_data *data, const double y[6],
                                  const double yd[6], const double ydd[6], double u_out[6],
                                  double *cond_out);

#endif
