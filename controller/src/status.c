/* rss6 controller core: status names. */
#include "rss6/status.h"

const char *rss6_status_name(rss6_status status)
{
    switch (status) {
    case RSS6_OK: return "RSS6_OK";
    case RSS6_ERR_NONFINITE_INPUT: return "RSS6_ERR_NONFINITE_INPUT";
    case RSS6_ERR_UNREACHABLE: return "RSS6_ERR_UNREACHABLE";
    case RSS6_ERR_JOINT_LIMIT: return "RSS6_ERR_JOINT_LIMIT";
    case RSS6_ERR_SINGULAR: return "RSS6_ERR_SINGULAR";
    case RSS6_ERR_NO_CONVERGENCE: return "RSS6_ERR_NO_CONVERGENCE";
    case RSS6_ERR_BAD_MODEL: return "RSS6_ERR_BAD_MODEL";
    case RSS6_ERR_NO_STATE: return "RSS6_ERR_NO_STATE";
    }
    return "RSS6_UNKNOWN_STATUS";
}
