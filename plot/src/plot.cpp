// gnuplot driver (plot.h). To be written.
#include "lfsim/plot/plot.h"
