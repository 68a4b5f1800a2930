// Report writer and sweep runner (report.h). To be written.
#include "lfsim/report/report.h"
