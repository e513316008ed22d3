// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Shared decoding for the libFuzzer targets: every target turns the fuzzer's bytes
// into recog3d inputs, calls the public API, and accepts a cv::Exception (a clear
// error) as a normal outcome. Anything else (a crash, a sanitizer report, a
// non-finite number in a returned result) is a finding.
#ifndef RECOG3D_FUZZ_COMMON_HPP
#define RECOG3D_FUZZ_COMMON_HPP

#include <fuzzer/FuzzedDataProvider.h>
#include <opencv2/recog3d.hpp>

#include <cmath>
#include <cstdlib>
#include <vector>

namespace recog3d_fuzz {

//! Any double, NaN, Inf and huge values included (half of the time a plain one).
inline double anyDouble(FuzzedDataProvider& in, double lo, double hi)
{
    if (in.ConsumeBool())
        return in.ConsumeFloatingPointInRange(lo, hi);
    return in.ConsumeFloatingPoint<double>();
}

inline cv::KeyPoint keypoint(FuzzedDataProvider& in)
{
    cv::KeyPoint k;
    k.pt.x = (float)anyDouble(in, -10., 700.);
    k.pt.y = (float)anyDouble(in, -10., 500.);
    k.size = (float)anyDouble(in, -1., 60.);
    k.angle = (float)anyDouble(in, -1., 360.);
    k.octave = in.ConsumeIntegral<int>();
    return k;
}

inline std::vector<cv::KeyPoint> keypoints(FuzzedDataProvider& in, int maxCount)
{
    std::vector<cv::KeyPoint> out(in.ConsumeIntegralInRange<int>(0, maxCount));
    for (cv::KeyPoint& k : out)
        k = keypoint(in);
    return out;
}

inline cv::Matx33d matrix(FuzzedDataProvider& in)
{
    cv::Matx33d M;
    for (int i = 0; i < 9; i++)
        M.val[i] = anyDouble(in, -3., 3.);
    return M;
}

inline bool finite(const cv::Matx33d& M)
{
    for (int i = 0; i < 9; i++)
        if (!std::isfinite(M.val[i]))
            return false;
    return true;
}

//! A finding that no sanitizer catches: abort so that libFuzzer keeps the input.
inline void require(bool ok)
{
    if (!ok)
        std::abort();
}

} // namespace recog3d_fuzz

#endif
