/*
 * Rss6PlantMuJoCo.fmu: the 6-RSS plant on MuJoCo's C API, on the shared FMI 2.0 adaptor.
 *
 * The robot is resources/rss6_robot.xml (generated from models/robot.toml by generate.py):
 * cranks on hinges, rods on universal joints (swing about the motor axis, then tilt about the
 * rod's z: the rod's idle spin is left out), the platform free, six connect equalities
 * closing the loops. The six MX-64T servos are models/mx64_servo.c (the Python plant's ServoBank in
 * C): each substep the PID's voltage gives the drive torque a - d*w, a as an applied joint
 * force and d as the hinge's damping, which implicitfast integrates implicitly. External
 * wrenches go in through mj_applyFT, the obstacle is a MuJoCo geom with contact. Variables,
 * model and settings: docs/plant.md. The controller's core is not linked: the start pose's
 * crank angles come from the closed-form leg solution below.
 *
 * MuJoCo's error handler is replaced by a longjmp back into the FMI call, so a MuJoCo error
 * is an fmi2Error with its message, never an exit of the host.
 */
#include <math.h>
#include <setjmp.h>
#include <stdio.h>
#include <stdlib.h>
#include <string.h>

#include <mujoco/mujoco.h>

#include "fmu_model.h"
#include "mx64_servo.h"
#include "plant_mujoco_generated.h"

#define N_LEGS 6
#define TEXT_SIZE 4096
#define MESSAGE_SIZE 1024
#define MUJOCO_MESSAGE_SIZE 256
#define BODY_NONE 0
#define BODY_PLATFORM 1
#define BODY_FIRST_CRANK 2
#define BODY_FIRST_ROD 8
#define N_EXT_BODIES 14
#define STICTION_SPEED_RAD_S 0.02

typedef struct {
    /* parameters */
    fmi2Integer substeps, obstacle_kind;
    double obstacle_point[3], obstacle_normal[3], obstacle_radius, obstacle_stiffness,
        obstacle_damping, start_pose[6];
    char robot_file[TEXT_SIZE], robot_overrides[TEXT_SIZE];
    /* inputs (checked at the next fmi2DoStep) */
    fmi2Integer goal[N_LEGS], ext_body;
    double ext_force[3], ext_torque[3], ext_point[3];
    /* outputs */
    fmi2Integer present_position[N_LEGS], present_speed[N_LEGS], present_load[N_LEGS],
        current_register[N_LEGS];
    double pose[6], twist[6], joint_angle[N_LEGS], joint_torque[N_LEGS], motor_torque[N_LEGS],
        applied_wrench[6], true_wrench[6], contact_point[3], contact_force[3], constraint_error;
    int truth_stale; /* true_wrench and constraint_error: computed on their first read */
    /* model */
    double values[PM_N_VALUES];
    mjModel *m;
    mjData *d;
    mx64_bank servo;
    int crank_qpos[N_LEGS], crank_dof[N_LEGS], rod_joint[N_LEGS], rod_qpos[N_LEGS],
        rod_dof[N_LEGS];
    int platform_qpos, platform_dof, body_id[N_EXT_BODIES], rod_end_site[N_LEGS],
        anchor_site[N_LEGS], robot_geom_first, robot_geom_last;
    double crank_rate[N_LEGS], drive_offset[N_LEGS], drive_damping[N_LEGS], crank_accel[N_LEGS];
    double noise_A[N_LEGS];
    unsigned long long noise_state;
    double time_s, model_timestep_s; /* the MJCF's time step: the longest substep */
    int warnings_seen;
    char failure[2 * MESSAGE_SIZE]; /* non-empty: every later step is refused */
} PlantData;

/* ---- MuJoCo errors: longjmp back into the FMI call that made them ------------------------ */

static jmp_buf *mujoco_jump;
static char mujoco_message[MUJOCO_MESSAGE_SIZE];

static void mujoco_error(const char *message)
{
    snprintf(mujoco_message, sizeof mujoco_message, "%s", message);
    if (mujoco_jump != NULL) {
        longjmp(*mujoco_jump, 1);
    }
}

static void mujoco_warning(const char *message)
{
    snprintf(mujoco_message, sizeof mujoco_message, "%s", message);
}

/* MuJoCo's handlers are process-wide (and shared with any other user of the same
 * libmujoco in the process, e.g. its Python bindings): they are ours only inside an FMI
 * call that runs MuJoCo, and the previous ones are back when it returns. */
static void (*previous_error)(const char *);
static void (*previous_warning)(const char *);

static void catch_mujoco(jmp_buf *jump)
{
    previous_error = mju_user_error;
    previous_warning = mju_user_warning;
    mju_user_error = mujoco_error;
    mju_user_warning = mujoco_warning;
    mujoco_jump = jump;
}

static void release_mujoco(void)
{
    mujoco_jump = NULL;
    mju_user_error = previous_error;
    mju_user_warning = previous_warning;
}

/* ---- defaults, parameters ---------------------------------------------------------------- */

static void setup_defaults(void *data)
{
    PlantData *p = data;
    static const double obstacle_point[] = PM_START_OBSTACLE_POINT,
                        obstacle_normal[] = PM_START_OBSTACLE_NORMAL,
                        start_pose[] = PM_START_START_POSE, goal[] = PM_START_DXL_GOAL_POSITION;
    static const double radius[] = PM_START_OBSTACLE_RADIUS,
                        stiffness[] = PM_START_OBSTACLE_STIFFNESS,
                        damping[] = PM_START_OBSTACLE_DAMPING;
    p->substeps = 1;
    p->obstacle_kind = 0;
    memcpy(p->obstacle_point, obstacle_point, sizeof p->obstacle_point);
    memcpy(p->obstacle_normal, obstacle_normal, sizeof p->obstacle_normal);
    memcpy(p->start_pose, start_pose, sizeof p->start_pose);
    p->obstacle_radius = radius[0];
    p->obstacle_stiffness = stiffness[0];
    p->obstacle_damping = damping[0];
    for (int i = 0; i < N_LEGS; ++i) {
        p->goal[i] = (fmi2Integer)goal[i];
        p->present_position[i] = (fmi2Integer)goal[i];
        p->current_register[i] = 2048;
    }
    memcpy(p->pose, start_pose, sizeof p->pose);
}

/* the robot values: nominal, then robot_overrides ('{"key": value, ...}' or 'key=value;...') */
static const char *skip_space(const char *s)
{
    while (*s == ' ' || *s == '\t' || *s == '\n' || *s == '\r') {
        ++s;
    }
    return s;
}

static int parse_number(const char **s, double *value)
{
    char *end;
    *value = strtod(*s, &end);
    if (end == *s) {
        return 0;
    }
    *s = end;
    return 1;
}

/* one value: a number or [numbers]; returns the count read, -1 on bad syntax */
static int parse_values(const char **s, double *values, int capacity)
{
    const char *c = skip_space(*s);
    int count = 0;
    if (*c != '[') {
        if (!parse_number(&c, &values[0])) {
            return -1;
        }
        *s = c;
        return 1;
    }
    c = skip_space(c + 1);
    while (*c != ']') {
        double value;
        if (!parse_number(&c, &value)) {
            return -1;
        }
        if (count < capacity) {
            values[count] = value;
        }
        ++count;
        c = skip_space(c);
        if (*c == ',') {
            c = skip_space(c + 1);
        } else if (*c != ']') {
            return -1;
        }
    }
    *s = c + 1;
    return count;
}

static int apply_override(double *robot_values, const char *key, size_t key_length,
                          const double *values, int count, char *message, size_t size)
{
    for (int k = 0; k < PM_N_KEYS; ++k) {
        const PmKey *entry = &PM_KEYS[k];
        if (strlen(entry->key) != key_length || strncmp(entry->key, key, key_length) != 0) {
            continue;
        }
        if (!entry->overridable) {
            snprintf(message, size, "%s: is built into the MuJoCo model and cannot be overridden",
                     entry->key);
            return -1;
        }
        if (count != entry->count) {
            snprintf(message, size, "%s: expected %d value(s), got %d", entry->key, entry->count,
                     count);
            return -1;
        }
        for (int i = 0; i < count; ++i) {
            if (!isfinite(values[i]) || values[i] < entry->lower || values[i] > entry->upper
                || (entry->whole && values[i] != floor(values[i]))) {
                snprintf(message, size, "%s: %g is outside [%g, %g]%s", entry->key, values[i],
                         entry->lower, entry->upper, entry->whole ? " or not whole" : "");
                return -1;
            }
            robot_values[entry->offset + i] = values[i];
        }
        return 0;
    }
    for (int k = 0; PM_FIXED_KEYS[k] != NULL; ++k) {
        if (strlen(PM_FIXED_KEYS[k]) == key_length && strncmp(PM_FIXED_KEYS[k], key, key_length) == 0) {
            snprintf(message, size, "%s: is built into the MuJoCo model and cannot be overridden",
                     PM_FIXED_KEYS[k]);
            return -1;
        }
    }
    snprintf(message, size, "%.*s: no such parameter", (int)key_length, key);
    return -1;
}

static int parse_overrides(double *robot_values, const char *text, char *message, size_t size)
{
    const char *s = skip_space(text);
    int json = *s == '{';
    double values[16];
    if (json) {
        s = skip_space(s + 1);
    }
    while (*s != '\0' && !(json && *s == '}')) {
        const char *key;
        size_t key_length;
        if (json) {
            if (*s != '"') {
                snprintf(message, size, "robot_overrides: not valid JSON near '%.20s'", s);
                return -1;
            }
            key = s + 1;
            const char *close = strchr(key, '"');
            if (close == NULL) {
                snprintf(message, size, "robot_overrides: unterminated key");
                return -1;
            }
            key_length = (size_t)(close - key);
            s = skip_space(close + 1);
            if (*s != ':') {
                snprintf(message, size, "robot_overrides: expected ':' after a key");
                return -1;
            }
        } else {
            key = s;
            while (*s != '\0' && *s != '=' && *s != ';') {
                ++s;
            }
            const char *end = s;
            while (end > key && (end[-1] == ' ' || end[-1] == '\t')) {
                --end;
            }
            key_length = (size_t)(end - key);
            if (*s != '=' || key_length == 0) {
                snprintf(message, size, "robot_overrides: '%.40s' is not key=value", key);
                return -1;
            }
        }
        ++s;
        int count = parse_values(&s, values, 16);
        if (count < 0) {
            snprintf(message, size, "robot_overrides: %.*s: expected a number or a list of numbers",
                     (int)key_length, key);
            return -1;
        }
        if (apply_override(robot_values, key, key_length, values, count, message, size) != 0) {
            return -1;
        }
        s = skip_space(s);
        if (*s == (json ? ',' : ';')) {
            s = skip_space(s + 1);
        } else if (*s != '\0' && !(json && *s == '}')) {
            snprintf(message, size, "robot_overrides: unexpected '%.20s'", s);
            return -1;
        }
    }
    return 0;
}

/* ---- model set-up ------------------------------------------------------------------------ */

static int lookup(const mjModel *m, int type, const char *name, char *message, size_t size)
{
    int id = mj_name2id(m, type, name);
    if (id < 0) {
        snprintf(message, size, "%s: not found in %s", name, PM_MJCF_NAME);
    }
    return id;
}

/* the robot's masses, inertias, gravity and rotor inertia from the values (overrides) */
static void apply_inertias(PlantData *p)
{
    mjModel *m = p->m;
    const double *v = p->values;
    int platform = p->body_id[BODY_PLATFORM];
    double full[9] = {v[PM_INERTIA_PLATFORM_INERTIA + 0], v[PM_INERTIA_PLATFORM_INERTIA + 3],
                      v[PM_INERTIA_PLATFORM_INERTIA + 4], v[PM_INERTIA_PLATFORM_INERTIA + 3],
                      v[PM_INERTIA_PLATFORM_INERTIA + 1], v[PM_INERTIA_PLATFORM_INERTIA + 5],
                      v[PM_INERTIA_PLATFORM_INERTIA + 4], v[PM_INERTIA_PLATFORM_INERTIA + 5],
                      v[PM_INERTIA_PLATFORM_INERTIA + 2]};
    double eigenvector[9];
    m->body_mass[platform] = v[PM_INERTIA_PLATFORM_MASS];
    mju_copy3(m->body_ipos + 3 * platform, v + PM_INERTIA_PLATFORM_COM);
    mju_eig3(m->body_inertia + 3 * platform, eigenvector, m->body_iquat + 4 * platform, full);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        int crank = p->body_id[BODY_FIRST_CRANK + leg], rod = p->body_id[BODY_FIRST_ROD + leg];
        m->body_mass[crank] = v[PM_INERTIA_CRANK_MASS];
        m->body_ipos[3 * crank] = v[PM_INERTIA_CRANK_COM_ALONG];
        mju_copy3(m->body_inertia + 3 * crank, v + PM_INERTIA_CRANK_INERTIA);
        m->body_mass[rod] = v[PM_INERTIA_ROD_MASS];
        m->body_ipos[3 * rod] = v[PM_INERTIA_ROD_COM_ALONG];
        m->body_inertia[3 * rod] = v[PM_INERTIA_ROD_INERTIA_AXIAL];
        m->body_inertia[3 * rod + 1] = v[PM_INERTIA_ROD_INERTIA_TRANSVERSE];
        m->body_inertia[3 * rod + 2] = v[PM_INERTIA_ROD_INERTIA_TRANSVERSE];
        m->dof_armature[p->crank_dof[leg]] = p->servo.c.reflected_inertia_kgm2;
    }
    mju_copy3(m->opt.gravity, v + PM_GRAVITY_VECTOR);
}

static int set_obstacle(PlantData *p, char *message, size_t size)
{
    mjModel *m = p->m;
    if (p->obstacle_kind == 0) {
        return 0;
    }
    if (p->obstacle_kind != 1 && p->obstacle_kind != 2) {
        snprintf(message, size, "obstacle_kind: must be 0, 1 or 2, got %d", (int)p->obstacle_kind);
        return -1;
    }
    if (!(p->obstacle_stiffness >= 0.0) || !(p->obstacle_damping >= 0.0)) {
        snprintf(message, size, "obstacle stiffness and damping: must not be negative");
        return -1;
    }
    int geom = lookup(m, mjOBJ_GEOM, p->obstacle_kind == 1 ? "obstacle_plane" : "obstacle_sphere",
                      message, size);
    if (geom < 0) {
        return -1;
    }
    /* the obstacle shrunk by the probes' radius: a probe sphere touches it where the
     * Exudyn plant's probe point touches the obstacle as given */
    mju_copy3(m->geom_pos + 3 * geom, p->obstacle_point);
    if (p->obstacle_kind == 1) {
        double norm = mju_norm3(p->obstacle_normal), normal[3];
        if (!(norm > 0.0)) {
            snprintf(message, size, "obstacle normal: must be a nonzero vector");
            return -1;
        }
        mju_scl3(normal, p->obstacle_normal, 1.0 / norm);
        mju_quatZ2Vec(m->geom_quat + 4 * geom, normal);
        mju_addToScl3(m->geom_pos + 3 * geom, normal, -PM_PROBE_RADIUS_M);
    } else {
        double r = p->obstacle_radius - PM_PROBE_RADIUS_M;
        if (!(r > 0.0)) {
            snprintf(message, size, "obstacle radius: must exceed the contact probes' radius "
                     "%g m, got %g", PM_PROBE_RADIUS_M, p->obstacle_radius);
            return -1;
        }
        m->geom_size[3 * geom] = r;
        m->geom_rbound[geom] = r;
        double aabb[6] = {0.0, 0.0, 0.0, r, r, r};
        mju_copy(m->geom_aabb + 6 * geom, aabb, 6);
    }
    m->geom_conaffinity[geom] = 1;
    /* MuJoCo's direct contact stiffness and damping (solref < 0: per unit of the contact's
     * effective mass, docs/plant.md) */
    m->geom_solref[mjNREF * geom] = -p->obstacle_stiffness;
    m->geom_solref[mjNREF * geom + 1] = -p->obstacle_damping;
    return 0;
}

static void rotation_rpy(const double rpy[3], double r[9])
{
    double cr = cos(rpy[0]), sr = sin(rpy[0]), cp = cos(rpy[1]), sp = sin(rpy[1]),
           cy = cos(rpy[2]), sy = sin(rpy[2]);
    double m[9] = {cy * cp, cy * sp * sr - sy * cr, cy * sp * cr + sy * sr,
                   sy * cp, sy * sp * sr + cy * cr, sy * sp * cr - cy * sr,
                   -sp,     cp * sr,                cp * cr};
    memcpy(r, m, sizeof m);
}

/* column j of a row-major 3x3 */
static void column(const double *r, int j, double out[3])
{
    out[0] = r[j];
    out[1] = r[3 + j];
    out[2] = r[6 + j];
}

/* The start configuration: for each leg the crank angle that puts the crank tip at rod
 * length from the anchor (the root nearer the home crank angle), the rod frame (x along
 * the rod, y in the plane of x and y_m), the platform's pose. */
static int start_configuration(PlantData *p, char *message, size_t size)
{
    mjData *d = p->d;
    double rotation[9], quat[4];
    for (int i = 0; i < 6; ++i) {
        if (!isfinite(p->start_pose[i])) {
            snprintf(message, size, "start_pose[%d]: must be finite", i + 1);
            return -1;
        }
    }
    rotation_rpy(p->start_pose + 3, rotation);
    mju_mat2Quat(quat, rotation);
    mju_copy3(d->qpos + p->platform_qpos, p->start_pose);
    mju_copy4(d->qpos + p->platform_qpos + 3, quat);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        const double *frame = PM_MOTOR_FRAMES_B[leg], *base = PM_BASE_POINTS_B[leg];
        double x_m[3], y_m[3], z_m[3], anchor[3], offset[3];
        column(frame, 0, x_m);
        column(frame, 1, y_m);
        column(frame, 2, z_m);
        mju_mulMatVec3(anchor, rotation, PM_ANCHORS_P[leg]);
        mju_addTo3(anchor, p->start_pose);
        mju_sub3(offset, anchor, base);
        double l1 = PM_CRANK_LENGTH_M, l2 = PM_ROD_LENGTH_M;
        double a = mju_dot3(offset, x_m), b = mju_dot3(offset, z_m);
        double c = (mju_dot3(offset, offset) + l1 * l1 - l2 * l2) / (2.0 * l1);
        double rho = sqrt(a * a + b * b);
        if (!(rho > 0.0) || fabs(c) > rho) {
            snprintf(message, size, "start_pose: leg %d cannot reach its anchor (unreachable pose)",
                     leg + 1);
            return -1;
        }
        double centre = atan2(b, a), spread = acos(c / rho);
        double roots[2] = {centre + spread, centre - spread}, best = 0.0, distance = INFINITY;
        for (int k = 0; k < 2; ++k) {
            double r = atan2(sin(roots[k]), cos(roots[k]));
            double gap = fabs(atan2(sin(r - PM_HOME_CRANK_RAD[leg]), cos(r - PM_HOME_CRANK_RAD[leg])));
            if (gap < distance) {
                distance = gap;
                best = r;
            }
        }
        if (best < PM_CRANK_LIMITS_RAD[0] || best > PM_CRANK_LIMITS_RAD[1]) {
            snprintf(message, size, "start_pose: crank %d at %.4f rad is outside its limits "
                     "[%.4f, %.4f] (unreachable pose)", leg + 1, best, PM_CRANK_LIMITS_RAD[0],
                     PM_CRANK_LIMITS_RAD[1]);
            return -1;
        }
        d->qpos[p->crank_qpos[leg]] = best;
        /* crank frame: x = cos x_m + sin z_m, y = y_m */
        double crank[9], cx[3], cz[3], tip[3], along[3], side[3], normal[3];
        for (int i = 0; i < 3; ++i) {
            cx[i] = cos(best) * x_m[i] + sin(best) * z_m[i];
            cz[i] = -sin(best) * x_m[i] + cos(best) * z_m[i];
            tip[i] = base[i] + l1 * cx[i];
        }
        for (int i = 0; i < 3; ++i) {
            crank[3 * i] = cx[i];
            crank[3 * i + 1] = y_m[i];
            crank[3 * i + 2] = cz[i];
        }
        mju_sub3(along, anchor, tip);
        mju_normalize3(along);
        mju_copy3(side, y_m);
        mju_addToScl3(side, along, -mju_dot3(y_m, along));
        mju_normalize3(side);
        mju_cross(normal, along, side);
        double rod[9], relative[9], body_ref[9], reference[4];
        for (int i = 0; i < 3; ++i) {
            rod[3 * i] = along[i];
            rod[3 * i + 1] = side[i];
            rod[3 * i + 2] = normal[i];
        }
        /* the universal joint's angles: Q = (crank * body_quat)^T * rod = R(a, swing) R(z, tilt)
         * with a (the motor axis in the rod's frame, normal to z), so Q z = R(a, swing) z */
        int rod_body = p->body_id[BODY_FIRST_ROD + leg];
        mju_copy4(reference, p->m->body_quat + 4 * rod_body);
        mju_quat2Mat(body_ref, reference);
        double parent[9], qz[3], axis[3], az[3], z[3] = {0.0, 0.0, 1.0}, swing_quat[4], swing[9],
               tilt[9];
        mju_mulMatMat(parent, crank, body_ref, 3, 3, 3);
        mju_mulMatTMat(relative, parent, rod, 3, 3, 3);
        mju_copy3(axis, p->m->jnt_axis + 3 * p->rod_joint[leg]);
        column(relative, 2, qz);
        mju_cross(az, axis, z);
        double swing_rad = atan2(mju_dot3(qz, az), mju_dot3(qz, z));
        mju_axisAngle2Quat(swing_quat, axis, swing_rad);
        mju_quat2Mat(swing, swing_quat);
        mju_mulMatTMat(tilt, swing, relative, 3, 3, 3);
        d->qpos[p->rod_qpos[leg]] = swing_rad;
        d->qpos[p->rod_qpos[leg] + 1] = atan2(tilt[3], tilt[0]);
    }
    mju_zero(d->qvel, p->m->nv);
    return 0;
}

/* ---- per-state quantities ---------------------------------------------------------------- */

static void read_cranks(PlantData *p, int present[N_LEGS])
{
    for (int leg = 0; leg < N_LEGS; ++leg) {
        p->crank_rate[leg] = p->d->qvel[p->crank_dof[leg]];
        present[leg] = mx64_position_register(&p->servo.c, leg, p->d->qpos[p->crank_qpos[leg]]);
    }
}

static double standard_normal(PlantData *p)
{
    /* splitmix64 into Box-Muller: one draw per call (the pair's second half is dropped) */
    double u[2];
    for (int k = 0; k < 2; ++k) {
        unsigned long long z = (p->noise_state += 0x9E3779B97F4A7C15ULL);
        z = (z ^ (z >> 30)) * 0xBF58476D1CE4E5B9ULL;
        z = (z ^ (z >> 27)) * 0x94D049BB133111EBULL;
        z ^= z >> 31;
        u[k] = ((double)(z >> 11) + 0.5) / 9007199254740992.0;
    }
    return sqrt(-2.0 * log(u[0])) * cos(2.0 * 3.14159265358979323846 * u[1]);
}

/* the outputs of the present state that need no kinematics; the noise draw of this state */
static void new_state_outputs(PlantData *p)
{
    const mjData *d = p->d;
    double current[N_LEGS], sensed[N_LEGS], rotation[9], omega[3];
    double sigma = p->values[PM_PLANT_CURRENT_NOISE_A];
    int present[N_LEGS];
    read_cranks(p, present);
    mx64_current(&p->servo, p->crank_rate, current);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        p->noise_A[leg] = sigma > 0.0 ? sigma * standard_normal(p) : 0.0;
        sensed[leg] = current[leg] + p->noise_A[leg];
        p->present_position[leg] = present[leg];
        p->joint_angle[leg] = d->qpos[p->crank_qpos[leg]];
        p->joint_torque[leg] = p->drive_offset[leg] - p->drive_damping[leg] * p->crank_rate[leg]
                               - p->servo.c.reflected_inertia_kgm2 * p->crank_accel[leg];
        p->motor_torque[leg] = p->servo.c.torque_per_current_Nm_per_A * current[leg];
    }
    int speed[N_LEGS], load[N_LEGS], current_register[N_LEGS];
    mx64_status_registers(&p->servo.c, p->crank_rate, current, sensed, speed, load, current_register);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        p->present_speed[leg] = speed[leg];
        p->present_load[leg] = load[leg];
        p->current_register[leg] = current_register[leg];
    }
    const double *position = d->qpos + p->platform_qpos;
    mju_quat2Mat(rotation, position + 3);
    p->pose[0] = position[0];
    p->pose[1] = position[1];
    p->pose[2] = position[2];
    p->pose[3] = atan2(rotation[7], rotation[8]);
    p->pose[4] = asin(fmax(-1.0, fmin(1.0, -rotation[6])));
    p->pose[5] = atan2(rotation[3], rotation[0]);
    mju_copy3(p->twist, d->qvel + p->platform_dof);
    mju_mulMatVec3(omega, rotation, d->qvel + p->platform_dof + 3);   /* local -> base */
    mju_copy3(p->twist + 3, omega);
    mju_copy3(p->applied_wrench, p->ext_force);
    mju_copy3(p->applied_wrench + 3, p->ext_torque);
    /* the obstacle's contact force on the robot over the last step, and the force-weighted
     * centre of the touching probes */
    double total[3] = {0.0, 0.0, 0.0}, weighted[3] = {0.0, 0.0, 0.0}, weight = 0.0;
    for (int k = 0; k < d->ncon; ++k) {
        const mjContact *contact = d->contact + k;
        double local[6], force[3];
        if (contact->exclude != 0 || contact->efc_address < 0) {
            continue;
        }
        mj_contactForce(p->m, d, k, local);
        mju_mulMatTVec3(force, contact->frame, local);     /* on geom[1], base frame */
        int robot_is_first = contact->geom[0] >= p->robot_geom_first
                             && contact->geom[0] <= p->robot_geom_last;
        if (robot_is_first) {
            mju_scl3(force, force, -1.0);
        }
        mju_addTo3(total, force);
        double magnitude = mju_norm3(force);   /* at the probe's centre, as the Exudyn plant */
        int probe = contact->geom[robot_is_first ? 0 : 1];
        mju_addToScl3(weighted, d->geom_xpos + 3 * probe, magnitude);
        weight += magnitude;
    }
    mju_copy3(p->contact_force, total);
    if (weight > 0.0) {
        mju_scl3(p->contact_point, weighted, 1.0 / weight);
    } else {
        mju_zero3(p->contact_point);
    }
    p->truth_stale = 1;
}

/* a scenario load as the force and moment about the body's COM (a rod's axial moment
 * dropped: its spin is idle), with the point of the force in the base frame */
static void scenario_load(const PlantData *p, double force[3], double moment[3], double point[3],
                          int *body)
{
    const mjData *d = p->d;
    int b = p->body_id[p->ext_body];
    const double *rotation = d->xmat + 9 * b;
    mju_mulMatVec3(point, rotation, p->ext_point);
    mju_addTo3(point, d->xpos + 3 * b);
    double arm[3], cross[3];
    mju_sub3(arm, point, d->xipos + 3 * b);
    mju_cross(cross, arm, p->ext_force);
    mju_add3(moment, p->ext_torque, cross);
    if (p->ext_body >= BODY_FIRST_ROD) {
        double axis[3];
        column(rotation, 0, axis);
        mju_addToScl3(moment, axis, -mju_dot3(moment, axis));
    }
    mju_copy3(force, p->ext_force);
    *body = b;
}

static int has_scenario_load(const PlantData *p)
{
    return p->ext_body != BODY_NONE
           && (mju_norm3(p->ext_force) > 0.0 || mju_norm3(p->ext_torque) > 0.0);
}

/* true_wrench: the scenario load and the contact forces as the generalised force
 * conjugate to y' = [x', rpy'], through MuJoCo's Jacobians: with the connect Jacobian
 * A = [A_p A_r] (platform dofs, the legs' dofs), the legs' velocities for a platform
 * velocity are -A_r^T (A_r A_r^T)^-1 A_p qp' (block-diagonal per leg, 3x3), so w_qp = f_p - A_p^T (A_r A_r^T)^-1 A_r f_r, and
 * w = [w_lin; E^T R w_ang] (the free joint's angular velocity is local). Also the loop
 * closure error: the largest connect mismatch. */
static void truth_outputs(PlantData *p)
{
    mjModel *m = p->m;
    mjData *d = p->d;
    int nv = m->nv;
    mj_kinematics(m, d);
    mj_comPos(m, d);
    p->constraint_error = 0.0;
    for (int leg = 0; leg < N_LEGS; ++leg) {
        double gap[3];
        mju_sub3(gap, d->site_xpos + 3 * p->rod_end_site[leg], d->site_xpos + 3 * p->anchor_site[leg]);
        p->constraint_error = fmax(p->constraint_error, mju_norm3(gap));
    }
    p->truth_stale = 0;
    mju_zero(p->true_wrench, 6);
    int loaded = has_scenario_load(p);
    if (!loaded && mju_norm3(p->contact_force) == 0.0) {
        return;
    }
    mj_markStack(d);
    mjtNum *f = mj_stackAllocNum(d, nv), *jac_a = mj_stackAllocNum(d, 3 * nv),
           *jac_b = mj_stackAllocNum(d, 3 * nv);
    mju_zero(f, nv);
    if (loaded) {
        double force[3], moment[3], point[3];
        int body;
        scenario_load(p, force, moment, point, &body);
        mj_applyFT(m, d, force, moment, d->xipos + 3 * body, body, f);
    }
    for (int k = 0; k < d->ncon; ++k) {
        const mjContact *contact = d->contact + k;
        double local[6], force[3], zero[3] = {0.0, 0.0, 0.0};
        if (contact->exclude != 0 || contact->efc_address < 0) {
            continue;
        }
        int robot = contact->geom[0] >= p->robot_geom_first && contact->geom[0] <= p->robot_geom_last
                    ? 0 : 1;
        mj_contactForce(m, d, k, local);
        mju_mulMatTVec3(force, contact->frame, local);
        if (robot == 0) {
            mju_scl3(force, force, -1.0);
        }
        int probe = contact->geom[robot];   /* frictionless: the force passes its centre */
        mj_applyFT(m, d, force, zero, d->geom_xpos + 3 * probe, m->geom_bodyid[probe], f);
    }
    double w_platform[6];
    mju_copy(w_platform, f + p->platform_dof, 6);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        /* A rows of this leg: rod end minus anchor; legs' columns: crank hinge + ball */
        mj_jacSite(m, d, jac_a, NULL, p->rod_end_site[leg]);
        mj_jacSite(m, d, jac_b, NULL, p->anchor_site[leg]);
        int cols[3] = {p->crank_dof[leg], p->rod_dof[leg], p->rod_dof[leg] + 1};
        double ar[3][3], ap[3][6], gram[9], rhs[3], lambda[3];
        for (int i = 0; i < 3; ++i) {
            for (int j = 0; j < 3; ++j) {
                ar[i][j] = jac_a[i * nv + cols[j]] - jac_b[i * nv + cols[j]];
            }
            for (int j = 0; j < 6; ++j) {
                ap[i][j] = jac_a[i * nv + p->platform_dof + j] - jac_b[i * nv + p->platform_dof + j];
            }
        }
        for (int i = 0; i < 3; ++i) {
            rhs[i] = 0.0;
            for (int j = 0; j < 3; ++j) {
                rhs[i] += ar[i][j] * f[cols[j]];
            }
            for (int k = 0; k < 3; ++k) {
                gram[3 * i + k] = 0.0;
                for (int j = 0; j < 3; ++j) {
                    gram[3 * i + k] += ar[i][j] * ar[k][j];
                }
            }
        }
        mju_cholFactor(gram, 3, 0.0);
        mju_cholSolve(lambda, gram, rhs, 3);
        for (int j = 0; j < 6; ++j) {
            for (int i = 0; i < 3; ++i) {
                w_platform[j] -= ap[i][j] * lambda[i];
            }
        }
    }
    mj_freeStack(d);
    /* angular part: local -> base (R w), then E^T */
    double rotation[9], world[3];
    mju_quat2Mat(rotation, d->qpos + p->platform_qpos + 3);
    mju_mulMatVec3(world, rotation, w_platform + 3);
    double pitch = p->pose[4], yaw = p->pose[5];
    double e[9] = {cos(yaw) * cos(pitch), -sin(yaw), 0.0,
                   sin(yaw) * cos(pitch), cos(yaw),  0.0,
                   -sin(pitch),           0.0,       1.0};
    mju_copy3(p->true_wrench, w_platform);
    mju_mulMatTVec3(p->true_wrench + 3, e, world);
}

/* MuJoCo's count of bad positions, velocities and accelerations (it resets the state on one) */
static int bad_state_warnings(const mjData *d)
{
    return d->warning[mjWARN_BADQPOS].number + d->warning[mjWARN_BADQVEL].number
           + d->warning[mjWARN_BADQACC].number;
}

/* ---- initialisation ---------------------------------------------------------------------- */

static void release(void *data)
{
    PlantData *p = data;
    if (p->d != NULL) {
        mj_deleteData(p->d);
        p->d = NULL;
    }
    if (p->m != NULL) {
        mj_deleteModel(p->m);
        p->m = NULL;
    }
}

static int resource_path(const FmuEnv *env, char *path, size_t size, char *message, size_t msize)
{
    const char *location = fmu_resource_location(env);
    if (strncmp(location, "file://", 7) == 0) {
        location += 7;
        if (strncmp(location, "localhost/", 10) == 0) {
            location += 9;
        }
    } else if (strncmp(location, "file:", 5) == 0) {
        location += 5;
    } else {
        snprintf(message, msize, "the importer gave no file: resource location ('%s')", location);
        return -1;
    }
    /* percent-decoding of the path */
    size_t n = 0;
    for (const char *c = location; *c != '\0' && n + 1 < size; ++c) {
        if (c[0] == '%' && c[1] != '\0' && c[2] != '\0') {
            char hex[3] = {c[1], c[2], '\0'};
            path[n++] = (char)strtol(hex, NULL, 16);
            c += 2;
        } else {
            path[n++] = *c;
        }
    }
    path[n] = '\0';
    while (n > 0 && path[n - 1] == '/') {
        path[--n] = '\0';
    }
    if (n + strlen(PM_MJCF_NAME) + 2 > size) {
        snprintf(message, msize, "resource path too long");
        return -1;
    }
    strcat(path, "/");
    strcat(path, PM_MJCF_NAME);
    return 0;
}

static mx64_params servo_params(const double *v)
{
    mx64_params s;
    s.gear_ratio = v[PM_MOTOR_GEAR_RATIO];
    s.supply_voltage_V = v[PM_MOTOR_SUPPLY_VOLTAGE];
    s.resistance_ohm = v[PM_MOTOR_RESISTANCE];
    s.torque_constant_Nm_per_A = v[PM_MOTOR_TORQUE_CONSTANT];
    s.gear_efficiency = v[PM_MOTOR_GEAR_EFFICIENCY];
    s.rotor_inertia_kgm2 = v[PM_MOTOR_ROTOR_INERTIA];
    s.current_limit_A = v[PM_MOTOR_CURRENT_LIMIT];
    s.coulomb_friction_Nm = v[PM_MOTOR_COULOMB_FRICTION];
    s.viscous_friction_Nms = v[PM_MOTOR_VISCOUS_FRICTION];
    for (int i = 0; i < N_LEGS; ++i) {
        s.zero_offset_ticks[i] = v[PM_SERVO_ZERO_OFFSET_TICKS + i];
        s.direction[i] = v[PM_SERVO_DIRECTION + i];
    }
    s.ticks_per_rev = v[PM_SERVO_TICKS_PER_REV];
    s.pid_rate_hz = v[PM_SERVO_PID_RATE_HZ];
    s.pwm_full_scale = v[PM_SERVO_PWM_FULL_SCALE];
    s.p_gain_register = v[PM_SERVO_P_GAIN_REGISTER];
    s.i_gain_register = v[PM_SERVO_I_GAIN_REGISTER];
    s.d_gain_register = v[PM_SERVO_D_GAIN_REGISTER];
    s.speed_unit_rpm = v[PM_SERVO_SPEED_UNIT_RPM];
    s.load_unit_fraction = v[PM_SERVO_LOAD_UNIT_FRACTION];
    s.current_unit_A = v[PM_SERVO_CURRENT_UNIT_A];
    s.stiction_speed_rad_s = STICTION_SPEED_RAD_S;
    return s;
}

static int find_ids(PlantData *p, char *message, size_t size)
{
    const mjModel *m = p->m;
    char name[32];
    p->body_id[BODY_NONE] = -1;
    if ((p->body_id[BODY_PLATFORM] = lookup(m, mjOBJ_BODY, "platform", message, size)) < 0) {
        return -1;
    }
    int joint = lookup(m, mjOBJ_JOINT, "platform", message, size);
    if (joint < 0) {
        return -1;
    }
    p->platform_qpos = m->jnt_qposadr[joint];
    p->platform_dof = m->jnt_dofadr[joint];
    for (int leg = 0; leg < N_LEGS; ++leg) {
        int ids[6];
        const char *patterns[6] = {"crank%d", "rod%d", "crank%d", "rod%d_swing", "rod%d_end",
                                   "anchor%d"};
        const int types[6] = {mjOBJ_BODY, mjOBJ_BODY, mjOBJ_JOINT, mjOBJ_JOINT, mjOBJ_SITE, mjOBJ_SITE};
        for (int k = 0; k < 6; ++k) {
            snprintf(name, sizeof name, patterns[k], leg + 1);
            if ((ids[k] = lookup(m, types[k], name, message, size)) < 0) {
                return -1;
            }
        }
        p->body_id[BODY_FIRST_CRANK + leg] = ids[0];
        p->body_id[BODY_FIRST_ROD + leg] = ids[1];
        p->crank_qpos[leg] = m->jnt_qposadr[ids[2]];
        p->crank_dof[leg] = m->jnt_dofadr[ids[2]];
        p->rod_joint[leg] = ids[3];   /* swing; the tilt hinge follows it (qpos, dof + 1) */
        p->rod_qpos[leg] = m->jnt_qposadr[ids[3]];
        p->rod_dof[leg] = m->jnt_dofadr[ids[3]];
        p->rod_end_site[leg] = ids[4];
        p->anchor_site[leg] = ids[5];
    }
    /* the robot's collision geoms: every geom not on the world body */
    p->robot_geom_first = m->ngeom;
    p->robot_geom_last = -1;
    for (int g = 0; g < m->ngeom; ++g) {
        if (m->geom_bodyid[g] != 0) {
            p->robot_geom_first = g < p->robot_geom_first ? g : p->robot_geom_first;
            p->robot_geom_last = g;
        }
    }
    return 0;
}

static fmi2Status initialise(PlantData *p, const FmuEnv *env, char *message, size_t size)
{
    char path[TEXT_SIZE], error[MESSAGE_SIZE] = "";
    memcpy(p->values, PM_NOMINAL_VALUES, sizeof p->values);
    if (p->robot_file[0] != '\0') {
        snprintf(message, size, "robot_file: the MuJoCo plant is generated from models/robot.toml "
                 "at build time; give changes as robot_overrides (got '%.200s')", p->robot_file);
        return fmi2Error;
    }
    if (p->substeps < 1) {
        snprintf(message, size, "substeps: must be a positive integer, got %d", (int)p->substeps);
        return fmi2Error;
    }
    if (parse_overrides(p->values, p->robot_overrides, message, size) != 0) {
        return fmi2Error;
    }
    const double *v = p->values;
    double ixx = v[PM_INERTIA_PLATFORM_INERTIA], iyy = v[PM_INERTIA_PLATFORM_INERTIA + 1],
           izz = v[PM_INERTIA_PLATFORM_INERTIA + 2];
    if (!(ixx > 0.0 && iyy > 0.0 && izz > 0.0 && ixx + iyy >= izz && iyy + izz >= ixx
          && izz + ixx >= iyy)) {
        snprintf(message, size, "inertia.platform.inertia: not a physical inertia tensor");
        return fmi2Error;
    }
    if (resource_path(env, path, sizeof path, message, size) != 0) {
        return fmi2Error;
    }
    p->m = mj_loadXML(path, NULL, error, sizeof error);
    if (p->m == NULL) {
        snprintf(message, size, "%s: %s", path, error);
        return fmi2Error;
    }
    p->d = mj_makeData(p->m);
    if (p->d == NULL) {
        snprintf(message, size, "MuJoCo: could not allocate its data");
        return fmi2Error;
    }
    if (find_ids(p, message, size) != 0) {
        return fmi2Error;
    }
    p->model_timestep_s = p->m->opt.timestep;
    mx64_params servo = servo_params(v);
    memset(&p->servo, 0, sizeof p->servo);
    mx64_constants_init(&p->servo.c, &servo);
    apply_inertias(p);
    if (set_obstacle(p, message, size) != 0) {
        return fmi2Error;
    }
    if (p->obstacle_kind == 0) {
        p->m->opt.disableflags |= mjDSBL_CONTACT;   /* nothing to touch: skip collision */
    }
    mj_setConst(p->m, p->d);
    if (start_configuration(p, message, size) != 0) {
        return fmi2Error;
    }
    mj_forward(p->m, p->d);
    p->time_s = 0.0;
    p->noise_state = (unsigned long long)v[PM_PLANT_NOISE_SEED];
    /* the goals start at the present ticks; the first PID sample is taken now (t = 0) */
    int present[N_LEGS];
    read_cranks(p, present);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        p->goal[leg] = present[leg];
    }
    mx64_pid_update(&p->servo, 0.0, p->goal, present);
    mx64_linear_drive(&p->servo, p->crank_rate, p->drive_offset, p->drive_damping);
    mju_zero(p->crank_accel, N_LEGS);
    p->warnings_seen = bad_state_warnings(p->d);
    new_state_outputs(p);
    truth_outputs(p);
    if (p->constraint_error > 1e-9) {
        snprintf(message, size, "start_pose: the loops do not close (%.3g m)", p->constraint_error);
        return fmi2Error;
    }
    return fmi2OK;
}

static fmi2Status exit_initialization(void *data, const FmuEnv *env)
{
    PlantData *p = data;
    char message[MESSAGE_SIZE] = "";
    jmp_buf jump;
    fmi2Status status;
    release(p);
    if (setjmp(jump) != 0) {
        release_mujoco();
        fmu_log(env, fmi2Error, "logStatusError", "initialisation failed: MuJoCo: %s", mujoco_message);
        release(p);
        return fmi2Error;
    }
    catch_mujoco(&jump);
    status = initialise(p, env, message, sizeof message);
    release_mujoco();
    if (status != fmi2OK) {
        fmu_log(env, fmi2Error, "logStatusError", "initialisation failed: %s", message);
        release(p);
    }
    return status;
}

/* ---- stepping ---------------------------------------------------------------------------- */

static int check_inputs(const PlantData *p, char *message, size_t size)
{
    static const char *names[3] = {"ext_force", "ext_torque", "ext_point"};
    const double *vectors[3] = {p->ext_force, p->ext_torque, p->ext_point};
    for (int leg = 0; leg < N_LEGS; ++leg) {
        if (p->goal[leg] < 0 || p->goal[leg] > 4095) {
            snprintf(message, size, "dxl_goal_position[%d]: goal position register must be in "
                     "0..4095, got %d", leg + 1, (int)p->goal[leg]);
            return -1;
        }
    }
    for (int k = 0; k < 3; ++k) {
        for (int i = 0; i < 3; ++i) {
            if (!isfinite(vectors[k][i])) {
                snprintf(message, size, "%s[%d]: must be finite, got %g", names[k], i + 1,
                         vectors[k][i]);
                return -1;
            }
        }
    }
    if (p->ext_body < BODY_NONE || p->ext_body >= N_EXT_BODIES) {
        snprintf(message, size, "ext_body: body index must be 0 (none), 1 (platform), 2..7 "
                 "(cranks) or 8..13 (rods), got %d", (int)p->ext_body);
        return -1;
    }
    return 0;
}

static int substep(PlantData *p, double t, double h, char *message, size_t size)
{
    mjModel *m = p->m;
    mjData *d = p->d;
    int present[N_LEGS];
    double rate_before[N_LEGS];
    read_cranks(p, present);
    mx64_pid_update(&p->servo, t, p->goal, present);
    mx64_linear_drive(&p->servo, p->crank_rate, p->drive_offset, p->drive_damping);
    /* The drive's damping d backward Euler, in the constraint solve too: with h*d added to
     * the hinge's armature and -d*w applied, (M + h D) a = f - D w is M a = f - D w_new.
     * (MuJoCo's own joint damping is implicit only after the constraint solve, which opens
     * the loops by some 1e-6 m when the damping is stiff.) */
    for (int leg = 0; leg < N_LEGS; ++leg) {
        m->dof_armature[p->crank_dof[leg]] = p->servo.c.reflected_inertia_kgm2
                                             + h * p->drive_damping[leg];
        rate_before[leg] = p->crank_rate[leg];
    }
    m->opt.timestep = h;
    mj_step1(m, d);
    mju_zero(d->qfrc_applied, m->nv);
    for (int leg = 0; leg < N_LEGS; ++leg) {
        d->qfrc_applied[p->crank_dof[leg]] = p->drive_offset[leg]
                                             - p->drive_damping[leg] * rate_before[leg];
    }
    if (has_scenario_load(p)) {
        double force[3], moment[3], point[3];
        int body;
        scenario_load(p, force, moment, point, &body);
        mj_applyFT(m, d, force, moment, d->xipos + 3 * body, body, d->qfrc_applied);
    }
    mj_step2(m, d);
    if (bad_state_warnings(d) != p->warnings_seen) {
        snprintf(message, size, "MuJoCo: bad state at t = %g (the simulation diverged: %s)",
                 t, mujoco_message);
        return -1;
    }
    for (int leg = 0; leg < N_LEGS; ++leg) {
        p->crank_accel[leg] = (d->qvel[p->crank_dof[leg]] - rate_before[leg]) / h;
    }
    return 0;
}

static fmi2Status do_step(void *data, fmi2Real t, fmi2Real h, const FmuEnv *env)
{
    PlantData *p = data;
    char message[MESSAGE_SIZE] = "";
    jmp_buf jump;
    if (p->failure[0] != '\0') {
        fmu_log(env, fmi2Error, "logStatusError", "do_step refused: %s", p->failure);
        return fmi2Discard;
    }
    if (p->m == NULL) {
        fmu_log(env, fmi2Error, "logStatusError", "do_step refused: the plant is not initialised");
        return fmi2Error;
    }
    if (check_inputs(p, message, sizeof message) != 0) {
        snprintf(p->failure, sizeof p->failure, "input refused: %s", message);
        fmu_log(env, fmi2Error, "logStatusError", "%s", p->failure);
        return fmi2Discard;
    }
    if (fabs(t - p->time_s) > 1e-9 * fmax(1.0, fabs(t))) {
        fmu_log(env, fmi2Error, "logStatusError",
                "do_step: t = %.17g does not continue the plant's time %.17g", t, p->time_s);
        return fmi2Error;
    }
    if (setjmp(jump) != 0) {
        release_mujoco();
        snprintf(p->failure, sizeof p->failure, "do_step at t = %g: MuJoCo: %s", t, mujoco_message);
        fmu_log(env, fmi2Error, "logStatusError", "%s", p->failure);
        return fmi2Error;
    }
    catch_mujoco(&jump);
    /* substeps per communication step, and at least one per model time step (1 ms: the
     * step the soft constraints are tuned for; 2 ms steps diverge within 0.1 s) */
    int steps = p->substeps;
    if (h / steps > p->model_timestep_s * (1.0 + 1e-9)) {
        steps = (int)ceil(h / p->model_timestep_s - 1e-9);
    }
    double sub = h / steps;
    for (int k = 0; k < steps; ++k) {
        if (substep(p, t + k * sub, sub, message, sizeof message) != 0) {
            release_mujoco();
            snprintf(p->failure, sizeof p->failure, "%s", message);
            fmu_log(env, fmi2Error, "logStatusError", "%s", message);
            return fmi2Error;
        }
    }
    p->time_s = t + h;
    new_state_outputs(p);
    release_mujoco();
    return fmi2OK;
}

/* ---- accessors --------------------------------------------------------------------------- */

typedef struct {
    fmi2ValueReference first;
    int count;
    size_t offset;
    int causality; /* 0 parameter, 1 input, 2 output */
    int lazy;      /* computed on first read */
} Slot;

#define SLOT(vr, n, field, causality, lazy) {vr, n, offsetof(PlantData, field), causality, lazy}

static const Slot REAL_SLOTS[] = {
    SLOT(PM_VR_OBSTACLE_POINT, 3, obstacle_point, 0, 0),
    SLOT(PM_VR_OBSTACLE_NORMAL, 3, obstacle_normal, 0, 0),
    SLOT(PM_VR_OBSTACLE_RADIUS, 1, obstacle_radius, 0, 0),
    SLOT(PM_VR_OBSTACLE_STIFFNESS, 1, obstacle_stiffness, 0, 0),
    SLOT(PM_VR_OBSTACLE_DAMPING, 1, obstacle_damping, 0, 0),
    SLOT(PM_VR_START_POSE, 6, start_pose, 0, 0),
    SLOT(PM_VR_EXT_FORCE, 3, ext_force, 1, 0),
    SLOT(PM_VR_EXT_TORQUE, 3, ext_torque, 1, 0),
    SLOT(PM_VR_EXT_POINT, 3, ext_point, 1, 0),
    SLOT(PM_VR_POSE, 6, pose, 2, 0),
    SLOT(PM_VR_TWIST, 6, twist, 2, 0),
    SLOT(PM_VR_JOINT_ANGLE, 6, joint_angle, 2, 0),
    SLOT(PM_VR_JOINT_TORQUE, 6, joint_torque, 2, 0),
    SLOT(PM_VR_MOTOR_TORQUE, 6, motor_torque, 2, 0),
    SLOT(PM_VR_APPLIED_WRENCH, 6, applied_wrench, 2, 0),
    SLOT(PM_VR_TRUE_WRENCH, 6, true_wrench, 2, 1),
    SLOT(PM_VR_CONTACT_POINT, 3, contact_point, 2, 0),
    SLOT(PM_VR_CONTACT_FORCE, 3, contact_force, 2, 0),
    SLOT(PM_VR_CONSTRAINT_ERROR, 1, constraint_error, 2, 1),
};

static const Slot INTEGER_SLOTS[] = {
    SLOT(PM_VR_SUBSTEPS, 1, substeps, 0, 0),
    SLOT(PM_VR_OBSTACLE_KIND, 1, obstacle_kind, 0, 0),
    SLOT(PM_VR_DXL_GOAL_POSITION, 6, goal, 1, 0),
    SLOT(PM_VR_EXT_BODY, 1, ext_body, 1, 0),
    SLOT(PM_VR_DXL_PRESENT_POSITION, 6, present_position, 2, 0),
    SLOT(PM_VR_DXL_PRESENT_SPEED, 6, present_speed, 2, 0),
    SLOT(PM_VR_DXL_PRESENT_LOAD, 6, present_load, 2, 0),
    SLOT(PM_VR_DXL_CURRENT, 6, current_register, 2, 0),
};

#define N_SLOTS(a) (sizeof(a) / sizeof((a)[0]))

/* the address of a value reference's element in the data block (NULL: no such variable) */
static char *element(const Slot *slots, size_t n, const void *data, fmi2ValueReference vr,
                     size_t item_size, const Slot **found)
{
    for (size_t k = 0; k < n; ++k) {
        if (vr >= slots[k].first && vr < slots[k].first + (fmi2ValueReference)slots[k].count) {
            *found = &slots[k];
            return (char *)data + slots[k].offset + (vr - slots[k].first) * item_size;
        }
    }
    return NULL;
}

/* outputs never, parameters only before stepping, inputs always */
static int settable(const Slot *slot, FmuPhase phase)
{
    return slot->causality == 1 || (slot->causality == 0 && phase != FMU_PHASE_STEPPING);
}

/* the lazy outputs of the present state, if not yet computed (a MuJoCo error leaves them) */
static void refresh_truth(PlantData *p)
{
    if (p->truth_stale && p->m != NULL) {
        jmp_buf jump;
        if (setjmp(jump) == 0) {
            catch_mujoco(&jump);
            truth_outputs(p);
        }
        release_mujoco();
        p->truth_stale = 0;
    }
}

static FmuAccess get_real(const void *data, fmi2ValueReference vr, fmi2Real *value)
{
    const Slot *slot;
    char *at = element(REAL_SLOTS, N_SLOTS(REAL_SLOTS), data, vr, sizeof(double), &slot);
    if (at == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (slot->lazy) {
        refresh_truth((PlantData *)data);   /* fills the instance's own data block */
    }
    *value = *(const double *)at;
    return FMU_ACCESS_OK;
}

/* An input is taken as it is and checked by the next fmi2DoStep (fmi2Discard, named); the
 * present state's truth is made first, with the inputs it had. */
static FmuAccess set_real(void *data, fmi2ValueReference vr, fmi2Real value, FmuPhase phase)
{
    const Slot *slot;
    char *at = element(REAL_SLOTS, N_SLOTS(REAL_SLOTS), data, vr, sizeof(double), &slot);
    if (at == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (!settable(slot, phase)) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (slot->causality == 0 && !isfinite(value)) {
        return FMU_ACCESS_BAD_VALUE;
    }
    if (slot->causality == 1) {
        refresh_truth(data);
    }
    *(double *)at = value;
    return FMU_ACCESS_OK;
}

static FmuAccess get_integer(const void *data, fmi2ValueReference vr, fmi2Integer *value)
{
    const Slot *slot;
    char *at = element(INTEGER_SLOTS, N_SLOTS(INTEGER_SLOTS), data, vr, sizeof(fmi2Integer), &slot);
    if (at == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    *value = *(const fmi2Integer *)at;
    return FMU_ACCESS_OK;
}

static FmuAccess set_integer(void *data, fmi2ValueReference vr, fmi2Integer value, FmuPhase phase)
{
    const Slot *slot;
    char *at = element(INTEGER_SLOTS, N_SLOTS(INTEGER_SLOTS), data, vr, sizeof(fmi2Integer), &slot);
    if (at == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (!settable(slot, phase)) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (slot->causality == 1) {
        refresh_truth(data);
    }
    *(fmi2Integer *)at = value;
    return FMU_ACCESS_OK;
}

static FmuAccess get_string(const void *data, fmi2ValueReference vr, fmi2String *value)
{
    const PlantData *p = data;
    if (vr == PM_VR_ROBOT_FILE) {
        *value = p->robot_file;
    } else if (vr == PM_VR_ROBOT_OVERRIDES) {
        *value = p->robot_overrides;
    } else {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    return FMU_ACCESS_OK;
}

static FmuAccess set_string(void *data, fmi2ValueReference vr, fmi2String value, FmuPhase phase)
{
    PlantData *p = data;
    char *target = vr == PM_VR_ROBOT_FILE ? p->robot_file
                   : vr == PM_VR_ROBOT_OVERRIDES ? p->robot_overrides : NULL;
    if (target == NULL) {
        return FMU_ACCESS_UNKNOWN_VR;
    }
    if (phase == FMU_PHASE_STEPPING) {
        return FMU_ACCESS_NOT_SETTABLE;
    }
    if (value == NULL || strlen(value) >= TEXT_SIZE) {
        return FMU_ACCESS_BAD_VALUE;
    }
    strcpy(target, value);
    return FMU_ACCESS_OK;
}

const FmuModel FMU_MODEL = {
    .guid = PM_GUID,
    .data_size = sizeof(PlantData),
    .setup_defaults = setup_defaults,
    .exit_initialization = exit_initialization,
    .do_step = do_step,
    .release = release,
    .get_real = get_real,
    .set_real = set_real,
    .get_integer = get_integer,
    .set_integer = set_integer,
    .get_string = get_string,
    .set_string = set_string,
};
