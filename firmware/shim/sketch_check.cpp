// Compiles the OpenCM 9.04 sketch on the host against the shim (CMake target pp_sketch_check).
#include "palmpick_opencm904/palmpick_opencm904.ino"
