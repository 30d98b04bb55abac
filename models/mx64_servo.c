/* mx64_servo.c: see mx64_servo.h. Every expression keeps ServoBank's order of operations. */
#include "mx64_servo.h"

#include <math.h>
#include <stddef.h>

#define DIRECTION_BIT 1024
#define MAGNITUDE_MAX 1023
#define CURRENT_ZERO 2048
#define REGISTER_MAX 4095

void mx64_constants_init(mx64_constants *c, const mx64_params *p)
{
    const double pi = 3.14159265358979323846;
    c->p = *p;
    c->kp = p->p_gain_register / 8.0;
    c->ki = p->i_gain_register * 1000.0 / 2048.0;
    c->kd = p->d_gain_register * 4.0 / 1000.0;
    c->pid_period_s = 1.0 / p->pid_rate_hz;
    c->ticks_per_rad = p->ticks_per_rev / (2.0 * pi);
    c->speed_unit_rad_s = p->speed_unit_rpm * (2.0 * pi / 60.0);
    c->back_emf_Vs_per_rad = p->torque_constant_Nm_per_A * p->gear_ratio;
    c->torque_per_current_Nm_per_A = p->gear_efficiency * p->gear_ratio * p->torque_constant_Nm_per_A;
    c->torque_per_voltage_Nm_per_V = c->torque_per_current_Nm_per_A / p->resistance_ohm;
    c->emf_damping_Nms = c->torque_per_voltage_Nm_per_V * c->back_emf_Vs_per_rad;
    c->stall_torque_Nm = c->torque_per_current_Nm_per_A * p->current_limit_A;
    c->reflected_inertia_kgm2 = p->gear_ratio * p->gear_ratio * p->rotor_inertia_kgm2;
}

static double clip(double x, double lower, double upper)
{
    return x < lower ? lower : (x > upper ? upper : x);
}

int mx64_position_register(const mx64_constants *c, int servo, double q_rad)
{
    double ticks = rint(c->p.zero_offset_ticks[servo] + c->p.direction[servo] * q_rad * c->ticks_per_rad);
    return (int)clip(ticks, 0.0, REGISTER_MAX);
}

void mx64_pid_sample(mx64_bank *b, const int goal_ticks[MX64_N], const int present_ticks[MX64_N])
{
    const mx64_constants *c = &b->c;
    const double period = c->pid_period_s, full = c->p.pwm_full_scale;
    for (int i = 0; i < MX64_N; ++i) {
        double error = (double)goal_ticks[i] - (double)present_ticks[i];
        double integral = b->integral_tick_s[i] + error * period;
        double raw = c->kp * error + c->ki * integral + c->kd * (error - b->error_ticks[i]) / period;
        if (fabs(raw) > full) {
            integral = b->integral_tick_s[i];
        }
        b->pwm[i] = raw > full ? full : (raw < -full ? -full : raw);
        b->integral_tick_s[i] = integral;
        b->error_ticks[i] = error;
        b->voltage_V[i] = c->p.direction[i] * b->pwm[i] / full * c->p.supply_voltage_V;
    }
}

void mx64_pid_update(mx64_bank *b, double t_s, const int goal_ticks[MX64_N],
                     const int present_ticks[MX64_N])
{
    double period_count = b->c.p.pid_rate_hz * t_s;
    while ((double)b->pid_count <= period_count + 1e-9) {
        mx64_pid_sample(b, goal_ticks, present_ticks);
        b->pid_count += 1;
    }
}

void mx64_linear_drive(const mx64_bank *b, const double qdot_rad_s[MX64_N],
                       double offset_Nm[MX64_N], double damping_Nms[MX64_N])
{
    const mx64_constants *c = &b->c;
    const double stiction = c->p.stiction_speed_rad_s, coulomb = c->p.coulomb_friction_Nm;
    for (int i = 0; i < MX64_N; ++i) {
        double voltage = b->voltage_V[i], qdot = qdot_rad_s[i];
        double unclipped = (voltage - c->back_emf_Vs_per_rad * qdot) / c->p.resistance_ohm;
        double offset, damping;
        if (fabs(unclipped) >= c->p.current_limit_A) {
            offset = copysign(c->stall_torque_Nm, unclipped);
            damping = 0.0 + c->p.viscous_friction_Nms;
        } else {
            offset = c->torque_per_voltage_Nm_per_V * voltage;
            damping = c->emf_damping_Nms + c->p.viscous_friction_Nms;
        }
        if (fabs(qdot) < stiction) {
            damping = damping + coulomb / stiction;
        } else {
            offset = offset - coulomb * copysign(1.0, qdot);
        }
        offset_Nm[i] = offset;
        damping_Nms[i] = damping;
    }
}

void mx64_current(const mx64_bank *b, const double qdot_rad_s[MX64_N], double current_A[MX64_N])
{
    const mx64_constants *c = &b->c;
    const double limit = c->p.current_limit_A;
    for (int i = 0; i < MX64_N; ++i) {
        double current = (b->voltage_V[i] - c->back_emf_Vs_per_rad * qdot_rad_s[i]) / c->p.resistance_ohm;
        current_A[i] = current > limit ? limit : (current < -limit ? -limit : current);
    }
}

static int signed_register(double value, double unit, int positive)
{
    double magnitude = rint(fabs(value) / unit);
    int m = magnitude > MAGNITUDE_MAX ? MAGNITUDE_MAX : (int)magnitude;
    return m + ((m > 0 && (value < 0.0) == positive) ? DIRECTION_BIT : 0);
}

void mx64_status_registers(const mx64_constants *c, const double qdot_rad_s[MX64_N],
                           const double current_A[MX64_N], const double *sensed_A,
                           int speed[MX64_N], int load[MX64_N], int current[MX64_N])
{
    const double limit = c->p.current_limit_A;
    for (int i = 0; i < MX64_N; ++i) {
        int positive = c->p.direction[i] > 0.0;
        double sensed = sensed_A != NULL ? sensed_A[i] : current_A[i];
        speed[i] = signed_register(qdot_rad_s[i], c->speed_unit_rad_s, positive);
        /* |i| / limit / unit, in ServoBank's order */
        double magnitude = rint(fabs(current_A[i]) / limit / c->p.load_unit_fraction);
        int m = magnitude > MAGNITUDE_MAX ? MAGNITUDE_MAX : (int)magnitude;
        load[i] = m + ((m > 0 && (current_A[i] < 0.0) == positive) ? DIRECTION_BIT : 0);
        double lsb = rint(sensed / c->p.current_unit_A);
        double reg = positive ? CURRENT_ZERO + lsb : CURRENT_ZERO - lsb;
        current[i] = (int)clip(reg, 0.0, REGISTER_MAX);
    }
}
