/* rss6 controller core: model validation and workspace reset. */
#include <math.h>
#include "internal.h"

void rss6i_set_failure(rss6_data *data, int leg, int joint)
{
    data->fail_leg = leg;
    data->fail_joint = joint;
}

/* The model's constants in the leg-indexed layout of rss6_model_cache, and the joint limits
 * as thresholds on sines and cosines, so that the limit check needs no atan2 or asin.
 * theta3 = asin s3 and the tilt limits lie in (-pi/2, pi/2) (rss6_model_check), where sin is
 * increasing: theta3 < lo iff s3 < sin lo. theta2 = atan2(s2, c2) = elbow acos c2 (sign s2 =
 * elbow), so theta2 lies in [lo, hi] iff acos c2 lies in [a, b] = [lo, hi] (elbow +1) or
 * [-hi, -lo] (elbow -1), and acos is decreasing on [-1, 1]: acos c2 < a iff c2 > cos a for a in
 * [0, pi] (never for a <= 0, always for a > pi), acos c2 > b iff c2 < cos b for b in [0, pi]
 * (always for b < 0, never for b >= pi). Decisions equal the angles' except within rounding
 * of a limit (the thresholds' and acos/asin's last bits). */
static void fill_model_cache(const rss6_model *model, rss6_model_cache *cache)
{
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        for (int k = 0; k < 3; ++k) {
            cache->platform_anchors_P[k][leg] = model->platform_anchors_P[leg][k];
            cache->base_points_B[k][leg] = model->base_points_B[leg][k];
            for (int col = 0; col < 3; ++col) {
                cache->motor_frames_B[k][col][leg] = model->motor_frames_B[leg][k][col];
            }
            cache->crank_axis_B[k][leg] = -1.0 * model->motor_frames_B[leg][k][1];
        }
    }
    const double *elbow_rad = model->elbow_angle_limits_rad;
    double low = model->elbow > 0 ? elbow_rad[0] : -elbow_rad[1];
    double high = model->elbow > 0 ? elbow_rad[1] : -elbow_rad[0];
    cache->limit_elbow_cos[0] = low <= 0.0 ? HUGE_VAL : low > RSS6_PI ? -HUGE_VAL : cos(low);
    cache->limit_elbow_cos[1] = high >= RSS6_PI ? -HUGE_VAL : high < 0.0 ? HUGE_VAL : cos(high);
    cache->limit_tilt_sin[0] = sin(model->rod_tilt_limits_rad[0]);
    cache->limit_tilt_sin[1] = sin(model->rod_tilt_limits_rad[1]);
    cache->limit_cone_cos = cos(model->platform_joint_cone_rad);
}

rss6_status rss6i_enter(const rss6_model *model, rss6_data *data, const double *a, int na,
                        const double *b, int nb)
{
    rss6i_set_failure(data, -1, -1);
    if (!data->model_checked && rss6_model_check(model) != RSS6_OK) {
        return RSS6_ERR_BAD_MODEL;
    }
    if (!data->model_checked || !data->model_cache_valid) { /* a model may change between
                                                             * calls unless model_checked */
        fill_model_cache(model, &data->model_cache);
        data->model_cache_valid = 1;
    }
    if (!rss6i_all_finite(a, na) || (b != NULL && !rss6i_all_finite(b, nb))) {
        return RSS6_ERR_NONFINITE_INPUT;
    }
    return RSS6_OK;
}

static int ordered_limits(const double limits[2])
{
    return limits[0] < limits[1];
}

static int orthonormal_right_handed(const double frame[3][3])
{
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            double dot = frame[0][i] * frame[0][j] + frame[1][i] * frame[1][j]
                         + frame[2][i] * frame[2][j];
            if (fabs(dot - (i == j ? 1.0 : 0.0)) > 1e-9) {
                return 0;
            }
        }
    }
    double det = frame[0][0] * (frame[1][1] * frame[2][2] - frame[1][2] * frame[2][1])
                 - frame[0][1] * (frame[1][0] * frame[2][2] - frame[1][2] * frame[2][0])
                 + frame[0][2] * (frame[1][0] * frame[2][1] - frame[1][1] * frame[2][0]);
    return det > 0.0;
}

static int physical_inertia(const double inertia[3][3])
{
    for (int i = 0; i < 3; ++i) {
        for (int j = 0; j < 3; ++j) {
            if (fabs(inertia[i][j] - inertia[j][i]) > 1e-12 * (1.0 + fabs(inertia[i][j]))) {
                return 0;
            }
        }
    }
    /* Positive definite by leading principal minors (Sylvester). */
    double m1 = inertia[0][0];
    double m2 = inertia[0][0] * inertia[1][1] - inertia[0][1] * inertia[1][0];
    double m3 = inertia[0][0] * (inertia[1][1] * inertia[2][2] - inertia[1][2] * inertia[2][1])
                - inertia[0][1] * (inertia[1][0] * inertia[2][2] - inertia[1][2] * inertia[2][0])
                + inertia[0][2] * (inertia[1][0] * inertia[2][1] - inertia[1][1] * inertia[2][0]);
    return m1 > 0.0 && m2 > 0.0 && m3 > 0.0;
}

rss6_status rss6_model_check(const rss6_model *model)
{
    if (model == NULL) {
        return RSS6_ERR_BAD_MODEL;
    }
    const double scalars[] = {
        model->crank_length_m, model->rod_length_m, model->platform_joint_cone_rad,
        model->singularity_cond_max, model->characteristic_length_m, model->platform_mass_kg,
        model->crank_mass_kg, model->crank_com_along_m, model->rod_mass_kg,
        model->rod_com_along_m, model->rod_inertia_axial_kgm2,
        model->rod_inertia_transverse_kgm2, model->rotor_inertia_reflected_kgm2,
    };
    if (!rss6i_all_finite(scalars, (int)(sizeof scalars / sizeof scalars[0]))
        || !rss6i_all_finite(&model->base_points_B[0][0], 3 * RSS6_N_LEGS)
        || !rss6i_all_finite(&model->motor_frames_B[0][0][0], 9 * RSS6_N_LEGS)
        || !rss6i_all_finite(&model->platform_anchors_P[0][0], 3 * RSS6_N_LEGS)
        || !rss6i_all_finite(model->crank_angle_limits_rad, 2)
        || !rss6i_all_finite(model->elbow_angle_limits_rad, 2)
        || !rss6i_all_finite(model->rod_tilt_limits_rad, 2)
        || !rss6i_all_finite(model->platform_com_P_m, 3)
        || !rss6i_all_finite(&model->platform_inertia_P_kgm2[0][0], 9)
        || !rss6i_all_finite(model->crank_inertia_kgm2, 3)
        || !rss6i_all_finite(model->gravity_B_mps2, 3)) {
        return RSS6_ERR_BAD_MODEL;
    }
    for (int leg = 0; leg < RSS6_N_LEGS; ++leg) {
        if (!orthonormal_right_handed(model->motor_frames_B[leg])) {
            return RSS6_ERR_BAD_MODEL;
        }
    }
    int ok = model->crank_length_m > 0.0 && model->rod_length_m > 0.0
             && (model->elbow == 1 || model->elbow == -1)
             && ordered_limits(model->crank_angle_limits_rad)
             && ordered_limits(model->elbow_angle_limits_rad)
             && ordered_limits(model->rod_tilt_limits_rad)
             && model->rod_tilt_limits_rad[0] > -RSS6_HALF_PI
             && model->rod_tilt_limits_rad[1] < RSS6_HALF_PI
             && model->platform_joint_cone_rad > 0.0 && model->platform_joint_cone_rad <= RSS6_PI
             && model->singularity_cond_max >= 1.0 && model->characteristic_length_m > 0.0
             && model->platform_mass_kg > 0.0 && physical_inertia(model->platform_inertia_P_kgm2)
             && model->crank_mass_kg > 0.0 && model->crank_inertia_kgm2[0] >= 0.0
             && model->crank_inertia_kgm2[1] >= 0.0 && model->crank_inertia_kgm2[2] >= 0.0
             && model->rod_mass_kg > 0.0 && model->rod_inertia_axial_kgm2 >= 0.0
             && model->rod_inertia_transverse_kgm2 >= 0.0
             && model->rotor_inertia_reflected_kgm2 >= 0.0;
    return ok ? RSS6_OK : RSS6_ERR_BAD_MODEL;
}

void rss6_data_init(rss6_data *data)
{
    for (int i = 0; i < RSS6_N_POSE; ++i) {
        data->pose[i] = 0.0;
    }
    data->Gu_valid = 0;
    data->cond = 0.0;
    data->fk_iterations = 0;
    data->fk_tolerance_rad = RSS6_FK_TOLERANCE_RAD;
    data->fk_step_matrix_valid = 0;
    data->fk_start_valid = 0;
    data->fk_previous_inverse_valid = 0;
    data->fk_chord_steps_ok = 0;
    data->condition_bound_ok = 0;
    data->crank_reference_ok = 0;
    data->model_checked = 0;
    data->model_cache_valid = 0;
    rss6i_set_failure(data, -1, -1);
}

void rss6_data_failure(const rss6_data *data, int *leg_out, int *joint_out)
{
    *leg_out = data->fail_leg;
    *joint_out = data->fail_joint;
}

#define RSS6_FIELD(field, type) \
    {#field, offsetof(rss6_model, field), sizeof(((rss6_model *)0)->field), type}
static const rss6_field_layout MODEL_LAYOUT[] = {
    RSS6_FIELD(base_points_B, 'd'), RSS6_FIELD(motor_frames_B, 'd'),
    RSS6_FIELD(platform_anchors_P, 'd'), RSS6_FIELD(crank_length_m, 'd'),
    RSS6_FIELD(rod_length_m, 'd'), RSS6_FIELD(elbow, 'i'),
    RSS6_FIELD(crank_angle_limits_rad, 'd'), RSS6_FIELD(elbow_angle_limits_rad, 'd'),
    RSS6_FIELD(rod_tilt_limits_rad, 'd'), RSS6_FIELD(platform_joint_cone_rad, 'd'),
    RSS6_FIELD(singularity_cond_max, 'd'), RSS6_FIELD(characteristic_length_m, 'd'),
    RSS6_FIELD(platform_mass_kg, 'd'), RSS6_FIELD(platform_com_P_m, 'd'),
    RSS6_FIELD(platform_inertia_P_kgm2, 'd'), RSS6_FIELD(crank_mass_kg, 'd'),
    RSS6_FIELD(crank_com_along_m, 'd'), RSS6_FIELD(crank_inertia_kgm2, 'd'),
    RSS6_FIELD(rod_mass_kg, 'd'), RSS6_FIELD(rod_com_along_m, 'd'),
    RSS6_FIELD(rod_inertia_axial_kgm2, 'd'), RSS6_FIELD(rod_inertia_transverse_kgm2, 'd'),
    RSS6_FIELD(rotor_inertia_reflected_kgm2, 'd'), RSS6_FIELD(gravity_B_mps2, 'd'),
    {NULL, 0, 0, 0}};

const rss6_field_layout *rss6_model_layout(void)
{
    return MODEL_LAYOUT;
}

size_t rss6_model_size(void)
{
    return sizeof(rss6_model);
}

size_t rss6_data_size(void)
{
    return sizeof(rss6_data);
}
