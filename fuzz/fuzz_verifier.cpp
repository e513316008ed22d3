// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Arbitrary keypoints, matches (indices in and out of range) and seeds through
// Hough voting and both verifiers.
#include "fuzz_common.hpp"

using namespace recog3d_fuzz;

static void checkVerification(const cv::Verification& v, size_t poolSize)
{
    if (v.decision == cv::VERIFY_REJECT)
        return;
    require(finite(v.transform));
    require(std::isfinite(v.score) && std::isfinite(v.inlierFraction) && std::isfinite(v.cost));
    require(v.numInliers == (int)v.inliers.size());
    for (int i : v.inliers)
        require(i >= 0 && (size_t)i < poolSize);
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    FuzzedDataProvider in(data, size);
    const std::vector<cv::KeyPoint> query = keypoints(in, 300), train = keypoints(in, 300);
    std::vector<cv::DMatch> matches(in.ConsumeIntegralInRange<int>(0, 400));
    const bool inRange = in.ConsumeBool();
    for (cv::DMatch& m : matches)
    {
        if (inRange && !query.empty() && !train.empty())
        {
            m.queryIdx = in.ConsumeIntegralInRange<int>(0, (int)query.size() - 1);
            m.trainIdx = in.ConsumeIntegralInRange<int>(0, (int)train.size() - 1);
        }
        else
        {
            m.queryIdx = in.ConsumeIntegral<int>();
            m.trainIdx = in.ConsumeIntegral<int>();
        }
        m.imgIdx = inRange ? 0 : in.ConsumeIntegral<int>();
        m.distance = (float)anyDouble(in, 0., 1.);
    }
    std::vector<int> seed(in.ConsumeIntegralInRange<int>(0, 60));
    for (int& s : seed)
        s = in.ConsumeIntegralInRange<int>(-2, (int)matches.size() + 1);
    const cv::Size trainSize(in.ConsumeIntegralInRange<int>(-1, 2000), in.ConsumeIntegralInRange<int>(-1, 2000));
    const cv::Size querySize(in.ConsumeIntegralInRange<int>(-1, 2000), in.ConsumeIntegralInRange<int>(-1, 2000));
    const cv::Matx33d seedTransform = in.ConsumeBool() ? matrix(in) : cv::Matx33d::zeros();

    try
    {
        std::vector<cv::HoughCluster> clusters;
        cv::SimilarityHough::create()->cluster(query, matches, { train }, { trainSize }, clusters);
        for (const cv::HoughCluster& c : clusters)
            for (int i : c.matches)
                require(i >= 0 && (size_t)i < matches.size());
    }
    catch (const cv::Exception&)
    {
    }
    try
    {
        checkVerification(cv::HomographyHoughVerifier::create()->verify(query, train, matches, seed, seedTransform,
                                                                       trainSize, querySize),
                          matches.size());
    }
    catch (const cv::Exception&)
    {
    }
    try
    {
        checkVerification(cv::AffineHoughVerifier::create()->verify(query, train, matches, seed, trainSize, querySize),
                          matches.size());
    }
    catch (const cv::Exception&)
    {
    }
    return 0;
}
