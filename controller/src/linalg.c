/* rss6 controller core: small dense linear algebra (6x6 inverse, Jacobi SVD condition) and the
 * platform's rotation and rate matrices. No allocation. */
#include <math.h>
#include "internal.h"

int rss6i_inverse6(const double a[6][6], double inverse[6][6])
{
    /* In-place Gauss-Jordan with row interchanges: the eliminations turn P A into I and, in
     * the same storage, I into (P A)^-1 = A^-1 P^T; the interchanges, undone as column swaps
     * in reverse order, then give A^-1. */
    double (*m)[6] = inverse;
    int swapped_with[6];
    for (int i = 0; i < 6; ++i) {
        for (int j = 0; j < 6; ++j) {
            m[i][j] = a[i][j];
        }
    }
    for (int k = 0; k < 6; ++k) {
        int best = k;
        for (int i = k + 1; i < 6; ++i) {
            if (fabs(m[i][k]) > fabs(m[best][k])) {
                best = i;
            }
        }
        if (m[best][k] == 0.0) {
            return -1;
        }
        swapped_with[k] = best;
        if (best != k) {
            for (int j = 0; j < 6; ++j) {
                double t = m[k][j];
                m[k][j] = m[best][j];
                m[best][j] = t;
            }
        }
        double pivot_inverse = 1.0 / m[k][k], pivot_row[6];
        m[k][k] = 1.0;
        for (int j = 0; j < 6; ++j) {
            pivot_row[j] = m[k][j] * pivot_inverse;
            m[k][j] = pivot_row[j];
        }
        for (int i = 0; i < 6; ++i) {
            if (i == k) {
                continue;
            }
            double factor = m[i][k];
            m[i][k] = 0.0;
            for (int j = 0; j < 6; ++j) {
                m[i][j] -= factor * pivot_row[j];
            }
        }
    }
    for (int k = 5; k >= 0; --k) {
        if (swapped_with[k] != k) {
            for (int i = 0; i < 6; ++i) {
                double t = m[i][k];
                m[i][k] = m[i][swapped_with[k]];
                m[i][swapped_with[k]] = t;
            }
        }
    }
    return 0;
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

void rss6i_pose_matrices(const double y[6], double R_BP[3][3], double E[3][3])
{
    double cr = cos(y[3]), sr = sin(y[3]);
    double cp = cos(y[4]), sp = sin(y[4]);
    double cy = cos(y[5]), sy = sin(y[5]);
    R_BP[0][0] = cy * cp; R_BP[0][1] = cy * sp * sr - sy * cr; R_BP[0][2] = cy * sp * cr + sy * sr;
    R_BP[1][0] = sy * cp; R_BP[1][1] = sy * sp * sr + cy * cr; R_BP[1][2] = sy * sp * cr - cy * sr;
    R_BP[2][0] = -sp;     R_BP[2][1] = cp * sr;                R_BP[2][2] = cp * cr;
    /* E's columns: roll axis Rz Ry e_x, pitch axis Rz e_y, yaw axis e_z. */
    E[0][0] = cy * cp; E[0][1] = -sy; E[0][2] = 0.0;
    E[1][0] = sy * cp; E[1][1] = cy;  E[1][2] = 0.0;
    E[2][0] = -sp;     E[2][1] = 0.0; E[2][2] = 1.0;
}

void rss6i_rate_matrix_dot_times_rate(const double E[3][3], const double yd[6], double out[3])
{
    /* d/dt(roll axis) = (yaw_dot e_z + pitch_dot pitch_axis) x roll axis,
     * d/dt(pitch axis) = yaw_dot e_z x pitch_axis. */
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
