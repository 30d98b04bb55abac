/* rss6 controller core: status codes returned by every core function.
 *
 * A function that returns anything but RSS6_OK leaves its outputs untouched unless its own
 * documentation says otherwise; it never writes NaN. Which leg and joint caused a failure
 * is available through rss6_data_failure() (model.h).
 */
#ifndef RSS6_STATUS_H
#define RSS6_STATUS_H

typedef enum rss6_status {
    RSS6_OK = 0,
    RSS6_ERR_NONFINITE_INPUT = 1, /* an input array holds NaN or Inf */
    RSS6_ERR_UNREACHABLE = 2,     /* a leg cannot close its loop at this pose */
    RSS6_ERR_JOINT_LIMIT = 3,     /* a joint (or the platform-joint cone) is outside its limits */
    RSS6_ERR_SINGULAR = 4,        /* scaled G_u (or a leg's 3x3 Jacobian) near singular */
    RSS6_ERR_NO_CONVERGENCE = 5,  /* forward kinematics did not converge */
    RSS6_ERR_BAD_MODEL = 6,       /* the model struct holds invalid constants */
    RSS6_ERR_NO_STATE = 7         /* estimate_wrench called before any pose was evaluated */
} rss6_status;

/* Upper-case name of a status ("RSS6_OK", ...); "RSS6_UNKNOWN_STATUS" for other values. */
const char *rss6_status_name(rss6_status status);

#endif
