/* rss6 controller core: kinematics of the 6-RUS model on its spanning tree.
 *
 * y (6): pose [x, y, z, roll, pitch, yaw], R_BP = Rz(yaw) Ry(pitch) Rx(roll).
 * q (24): spanning-tree coordinates, q[0:6] = y, q[6+3i+j] = theta_{j+1} of leg i.
 * G (24x6, row-major): dgamma/dy, so qd = G yd and qdd = G ydd + g.
 * G_u (6x6): rows 6, 9, ..., 21 of G. Its condition number is the 2-norm condition (exact,
 * one-sided Jacobi SVD) of G_u with its three rotation columns divided by
 * characteristic_length_m.
 * All functions check inputs for NaN/Inf and never write NaN.
 */
#ifndef RSS6_KINEMATICS_H
#define RSS6_KINEMATICS_H

#include "rss6/model.h"

/* q = gamma(y), closed form per leg. RSS6_ERR_UNREACHABLE leaves q_out untouched;
 * RSS6_ERR_JOINT_LIMIT still writes the (finite) solution to q_out. The failing leg/joint
 * is in rss6_data_failure(). */
rss6_status rss6_ik(const rss6_model *model, rss6_data *data, const double y[6],
                    double q_out[24]);

/* G = dgamma/dy (24x6, row-major) and g = dG/dt yd (24), analytic. Either output may be
 * NULL; yd may be NULL (taken as zero, so g = 0). Joint limits are not checked here; a leg
 * whose 3x3 Jacobian is singular gives RSS6_ERR_SINGULAR. Leaves q, qd (= G yd), G, g and
 * G_u^-1 in data. */
rss6_status rss6_loop_jacobian(const rss6_model *model, rss6_data *data, const double y[6],
                               const double yd[6], double G_out[144], double g_out[24]);

/* Feasibility of a commanded pose: reachable, every joint within its limits, scaled G_u
 * condition <= singularity_cond_max. Writes the condition (when computable) to *cond_out
 * (may be NULL), also when the status is RSS6_ERR_JOINT_LIMIT or RSS6_ERR_SINGULAR. */
rss6_status rss6_check_pose(const rss6_model *model, rss6_data *data, const double y[6],
                            double *cond_out);

/* Forward kinematics: the pose whose crank angles are q_a, by Newton iteration
 * y <- y + G_u^{-1} (q_a - theta1(y)) from y_guess, to data->fk_tolerance_rad
 * (RSS6_FK_TOLERANCE_RAD = 1e-12 rad after rss6_data_init); a step that leaves the
 * reachable set is halved (up to 30 times) before RSS6_ERR_UNREACHABLE. Joint limits are not
 * checked (measured states are what they are); singular G_u on the way gives
 * RSS6_ERR_SINGULAR, too many steps RSS6_ERR_NO_CONVERGENCE. Leaves the pose, q, G, G_u^-1
 * and the condition in data. */
rss6_status rss6_forward_kinematics(const rss6_model *model, rss6_data *data,
                                    const double q_a[6], const double y_guess[6],
                                    double y_out[6]);

#endif
