/* The portable core, compiled into the sketch: arduino-mk builds the .c files of the sketch
 * folder only, so this one includes the core's sources from firmware/core. */
#include "../core/rig_crc.c"
#include "../core/rig_proto.c"
#include "../core/rig_core.c"
