// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_PERF_PRECOMP_HPP
#define OPENCV_RECOG3D_PERF_PRECOMP_HPP

#include "opencv2/ts.hpp"
#include "opencv2/ts/ts_perf.hpp"
#include "opencv2/calib3d.hpp"
#include "../perf_scenarios.hpp"

namespace opencv_test {
using namespace perf;
}

#endif
