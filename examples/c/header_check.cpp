// vdrone.h from C++17: the test command compiles this with `c++ -std=c++17 -fsyntax-only`.
#include "vdrone.h"

#include <type_traits>

static_assert(std::is_standard_layout<VdCascadeParams>::value, "plain C struct");
static_assert(std::is_trivially_copyable<VdRotationalOutput>::value, "plain C struct");
static_assert(sizeof(VdCascade) == VD_CASCADE_STORAGE_WORDS * 8, "opaque storage size");

int vdrone_header_check() {
    VdCascadeParams params{};
    VdError error{};
    static VdCascade cascade;
    if (vd_cascade_params_default(&params) != VD_STATUS_OK) return 1;
    return vd_cascade_init(&cascade, &params, &error) == VD_STATUS_OK ? 0 : 1;
}
