// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Arbitrary 3x3 matrices (singular, non-finite, identical, huge) and point sets
// through the two-plane evaluation and the pose, with every available backend.
#include "fuzz_common.hpp"

using namespace recog3d_fuzz;

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    FuzzedDataProvider in(data, size);
    const cv::Matx33d H1 = matrix(in), H2 = in.ConsumeBool() ? H1 : matrix(in);
    std::vector<cv::Point2d> p1(in.ConsumeIntegralInRange<int>(0, 80)), p2(p1.size());
    for (size_t i = 0; i < p1.size(); i++)
    {
        p1[i] = cv::Point2d(anyDouble(in, 0., 640.), anyDouble(in, 0., 480.));
        p2[i] = cv::Point2d(anyDouble(in, 0., 640.), anyDouble(in, 0., 480.));
    }
    const cv::Matx33d K1 = in.ConsumeBool() ? cv::Matx33d(600, 0, 320, 0, 600, 240, 0, 0, 1) : matrix(in);
    const cv::Matx33d K2 = in.ConsumeBool() ? K1 : matrix(in);
    const int refinement = in.ConsumeIntegralInRange<int>(0, 2);

    cv::Ptr<cv::TwoPlaneEpipolarConsistency> tp = cv::TwoPlaneEpipolarConsistency::create();
    if (cv::TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(refinement))
        tp->setPoseRefinement(refinement);
    try
    {
        cv::TwoPlaneResult r = tp->evaluate(H1, H2, p1, p2);
        if (r.decision != cv::TWO_PLANE_NO_3D_EVIDENCE)
        {
            require(std::isfinite(r.consistencyError) && finite(r.F));
            if (tp->computePose(r, K1, K2, p1, p2))
                require(finite(r.R) && finite(r.E) && std::isfinite(r.t[0]) && std::isfinite(r.t[1]) &&
                        std::isfinite(r.t[2]));
        }
    }
    catch (const cv::Exception&)
    {
    }
    return 0;
}
