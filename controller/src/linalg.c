/* rss6 controller core: small dense linear algebra (6x6 LU, Jacobi SVD condition) and the
 * platform's rotation and rate matrices. No allocation. */
#include <math.h>
#include "internal.h"

int rss6i_lu6(double a[6][6], int pivot[6])
{
    for (int k = 0; k < 6; ++k) {
        int best = k;
        for (int i = k + 1; i < 6; ++i) {
            if (fabs(a[i][k]) > fabs(a[best][k])) {
                best = i;
            }
        }
        pivot[k] = best;
        if (a[best][k] == 0.0) {
            return -1;
        }
        if (best != k) {
            for (int j = 0; j < 6; ++j) {
                double t = a[k][j];
                a[k][j] = a[best][j];
                a[best][j] = t;
            }
        }
        for (int i = k + 1; i < 6; ++i) {
            double factor = a[i][k] / a[k][k];
            a[i][k] = factor;
            for (int j = k + 1; j < 6; ++j) {
                a[i][j] -= factor * a[k][j];
            }
        }
    }
    return 0;
}

void rss6i_lu6_solve(const double lu[6][6], const int pivot[6], const double b[6], double x[6])
{
    double z[6];
    for (int i = 0; i < 6; ++i) {
        z[i] = b[i];
    }
    for (int k = 0; k < 6; ++k) { /* apply the row swaps in order */
        double t = z[k];
        z[k] = z[pivot[k]];
        z[pivot[k]] = t;
    }
    for (int i = 0; i < 6; ++i) { /* L z = P b, unit diagonal */
        for (int j = 0; j < i; ++j) {
            z[i] -= lu[i][j] * z[j];
        }
    }
    for (int i = 5; i >= 0; --i) { /* U x = z */
        for (int j = i + 1; j < 6; ++j) {
            z[i] -= lu[i][j] * z[j];
        }
        z[i] /= lu[i][i];
    }
    for (int i = 0; i < 6; ++i) {
        x[i] = z[i];
    }
}

void rss6i_lu6_solve_t(const double lu[6][6], const int pivot[6], const double b[6], double x[6])
{
    /* P A = L U, so A^T = U^T L^T P: solve U^T w = b, L^T v = w, x = P^T v. */
    double z[6];
    for (int i = 0; i < 6; ++i) {
        z[i] = b[i];
    }
    for (int i = 0; i < 6; ++i) {
        for (int j = 0; j < i; ++j) {
            z[i] -= lu[j][i] * z[j];
        }
        z[i] /= lu[i][i];
    }
    for (int i = 5; i >= 0; --i) {
        for (int j = i + 1; j < 6; ++j) {
            z[i] -= lu[j][i] * z[j];
        }
    }
    for (int k = 5; k >= 0; --k) { /* undo the row swaps in reverse order */
        double t = z[k];
        z[k] = z[pivot[k]];
        z[pivot[k]] = t;
    }
    for (int i = 0; i < 6; ++i) {
        x[i] = z[i];
    }
}

double rss6i_cond6(const double a[6][6])
{
    /* One-sided (Hestenes) Jacobi: rotate column pairs until all are orthogonal; the
     * singular values are then the column norms. Columns stored as rows of u, their squared
     * norms kept in norm2 and updated by each rotation. A pair counts as orthogonal when
     * |u_i.u_j| <= 1e-7 |u_i||u_j|; the column norms' relative error is second order in
     * that. The norms are recomputed from the columns at the end. */
    double u[6][6], norm2[6];
    for (int i = 0; i < 6; ++i) {
        for (int j = 0; j < 6; ++j) {
            u[j][i] = a[i][j];
        }
    }
    for (int i = 0; i < 6; ++i) {
        norm2[i] = 0.0;
        for (int k = 0; k < 6; ++k) {
            norm2[i] += u[i][k] * u[i][k];
        }
    }
    for (int sweep = 0; sweep < 30; ++sweep) {
        int rotated = 0;
        for (int i = 0; i < 5; ++i) {
            for (int j = i + 1; j < 6; ++j) {
                double gamma = 0.0;
                for (int k = 0; k < 6; ++k) {
                    gamma += u[i][k] * u[j][k];
                }
                if (fabs(gamma) <= 1e-7 * sqrt(norm2[i] * norm2[j])) {
                    continue;
                }
                rotated = 1;
                double zeta = (norm2[j] - norm2[i]) / (2.0 * gamma);
                double t = (zeta >= 0.0 ? 1.0 : -1.0) / (fabs(zeta) + sqrt(1.0 + zeta * zeta));
                double c = 1.0 / sqrt(1.0 + t * t);
                double s = c * t;
                for (int k = 0; k < 6; ++k) {
                    double ui = u[i][k], uj = u[j][k];
                    u[i][k] = c * ui - s * uj;
                    u[j][k] = s * ui + c * uj;
                }
                norm2[i] -= t * gamma;
                norm2[j] += t * gamma;
            }
        }
        if (!rotated) {
            break;
        }
    }
    double largest = 0.0, smallest = HUGE_VAL;
    for (int i = 0; i < 6; ++i) {
        norm2[i] = 0.0;
        for (int k = 0; k < 6; ++k) {
            norm2[i] += u[i][k] * u[i][k];
        }
        largest = norm2[i] > largest ? norm2[i] : largest;
        smallest = norm2[i] < smallest ? norm2[i] : smallest;
    }
    return smallest > 0.0 ? sqrt(largest / smallest) : HUGE_VAL;
}

void rss6i_pose_rotation(const double y[6], double R[3][3])
{
    double cr = cos(y[3]), sr = sin(y[3]);
    double cp = cos(y[4]), sp = sin(y[4]);
    double cy = cos(y[5]), sy = sin(y[5]);
    R[0][0] = cy * cp; R[0][1] = cy * sp * sr - sy * cr; R[0][2] = cy * sp * cr + sy * sr;
    R[1][0] = sy * cp; R[1][1] = sy * sp * sr + cy * cr; R[1][2] = sy * sp * cr - cy * sr;
    R[2][0] = -sp;     R[2][1] = cp * sr;                R[2][2] = cp * cr;
}

void rss6i_rate_matrix(const double y[6], double E[3][3])
{
    /* Columns: roll axis Rz Ry e_x, pitch axis Rz e_y, yaw axis e_z. */
    double cp = cos(y[4]), sp = sin(y[4]);
    double cy = cos(y[5]), sy = sin(y[5]);
    E[0][0] = cy * cp; E[0][1] = -sy; E[0][2] = 0.0;
    E[1][0] = sy * cp; E[1][1] = cy;  E[1][2] = 0.0;
    E[2][0] = -sp;     E[2][1] = 0.0; E[2][2] = 1.0;
}

void rss6i_rate_matrix_dot_times_rate(const double y[6], const double yd[6], double out[3])
{
    /* d/dt(roll axis) = (yaw_dot e_z + pitch_dot pitch_axis) x roll axis,
     * d/dt(pitch axis) = yaw_dot e_z x pitch_axis. */
    double E[3][3];
    rss6i_rate_matrix(y, E);
    double roll_axis[3] = {E[0][0], E[1][0], E[2][0]};
    double pitch_axis[3] = {E[0][1], E[1][1], E[2][1]};
    double frame_rate[3] = {yd[4] * pitch_axis[0], yd[4] * pitch_axis[1],
                            yd[4] * pitch_axis[2] + yd[5]};
    double yaw_rate[3] = {0.0, 0.0, yd[5]};
    double roll_axis_dot[3], pitch_axis_dot[3];
    v3_cross(frame_rate, roll_axis, roll_axis_dot);
    v3_cross(yaw_rate, pitch_axis, pitch_axis_dot);
    for (int k = 0; k < 3; ++k) {
        out[k] = yd[3] * roll_axis_dot[k] + yd[4] * pitch_axis_dot[k];
    }
}
