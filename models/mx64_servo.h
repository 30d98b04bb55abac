/*
 * mx64_servo.h: the MX-64T servo model in C99, the same equations and the same arithmetic
 * as models/mx64.py's ServoBank (PID in register units, voltage, current, the piecewise-
 * affine drive torque a - d*w with friction, the status registers), so a C plant and the
 * Python plant model one servo. tests/test_mx64_servo_c.py checks it against ServoBank
 * value by value. Units and signs: docs/plant.md ("Actuators: MX-64T").
 */
#ifndef RSS6_MX64_SERVO_H
#define RSS6_MX64_SERVO_H

#define MX64_N 6

/* robot.toml's [motor] and [servo] values (SI unless named) */
typedef struct {
    double gear_ratio, supply_voltage_V, resistance_ohm, torque_constant_Nm_per_A;
    double gear_efficiency, rotor_inertia_kgm2, current_limit_A;
    double coulomb_friction_Nm, viscous_friction_Nms;
    double zero_offset_ticks[MX64_N], direction[MX64_N];
    double ticks_per_rev, pid_rate_hz, pwm_full_scale;
    double p_gain_register, i_gain_register, d_gain_register;
    double speed_unit_rpm, load_unit_fraction, current_unit_A;
    double stiction_speed_rad_s; /* width of the regularised Coulomb friction's linear zone */
} mx64_params;

/* derived constants (as models/mx64.py's MotorConstants / ServoConstants properties) */
typedef struct {
    mx64_params p;
    double kp, ki, kd, pid_period_s, ticks_per_rad, speed_unit_rad_s;
    double back_emf_Vs_per_rad, torque_per_current_Nm_per_A, torque_per_voltage_Nm_per_V;
    double emf_damping_Nms, stall_torque_Nm, reflected_inertia_kgm2;
} mx64_constants;

/* six servos: constants plus the PID state and the voltage held between samples */
typedef struct {
    mx64_constants c;
    double integral_tick_s[MX64_N], error_ticks[MX64_N], pwm[MX64_N], voltage_V[MX64_N];
    long pid_count; /* samples taken so far */
} mx64_bank;

void mx64_constants_init(mx64_constants *c, const mx64_params *p);

/* present position register: the tick nearest the joint angle, saturated to 0..4095 */
int mx64_position_register(const mx64_constants *c, int servo, double q_rad);

/* one PID sample on all six servos (ServoBank.pid then .voltage) */
void mx64_pid_sample(mx64_bank *b, const int goal_ticks[MX64_N], const int present_ticks[MX64_N]);

/* the samples due at time t (sample k at k / pid_rate_hz, as the plants run them) */
void mx64_pid_update(mx64_bank *b, double t_s, const int goal_ticks[MX64_N],
                     const int present_ticks[MX64_N]);

/* drive torque tau = offset - damping * w at the joint rates w (ServoBank.linear_drive) */
void mx64_linear_drive(const mx64_bank *b, const double qdot_rad_s[MX64_N],
                       double offset_Nm[MX64_N], double damping_Nms[MX64_N]);

/* joint-side motor current (ServoBank.current) */
void mx64_current(const mx64_bank *b, const double qdot_rad_s[MX64_N], double current_A[MX64_N]);

/* present speed, present load and current registers (ServoBank.status_registers); sensed:
 * the current as the current sense reads it (NULL: current_A) */
void mx64_status_registers(const mx64_constants *c, const double qdot_rad_s[MX64_N],
                           const double current_A[MX64_N], const double *sensed_A,
                           int speed[MX64_N], int load[MX64_N], int current[MX64_N]);

#endif
