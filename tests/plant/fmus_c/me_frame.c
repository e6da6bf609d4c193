/* The FMI functions of the frame (me_frame.h): FMI 3.0 when compiled with -DFMI3, else FMI 2.0. */
#ifdef FMI3
#include "fmi3_me_frame.c"
#else
#include "fmi2_me_frame.c"
#endif
