// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

TEST(Recog3D_AffineHoughVerifier, recovers_similarity_among_outliers)
{
    const Matx33d S(0.8 * std::cos(0.5), -0.8 * std::sin(0.5), 150, 0.8 * std::sin(0.5), 0.8 * std::cos(0.5), 90, 0, 0, 1);
    const PlaneScene s = makePlaneScene(S, 60, 120, 11, 1.0, Size(400, 300), Size(640, 480));
    std::vector<HoughCluster> clusters;
    SimilarityHough::create()->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    ASSERT_FALSE(clusters.empty());
    const Verification v = AffineHoughVerifier::create()->verify(s.query, s.train, s.matches, clusters[0].matches,
                                                                 s.trainSize, s.querySize);
    EXPECT_EQ(VERIFY_ACCEPT, v.decision);
    EXPECT_GT(v.probability, 0.98);
    int tp = 0;
    for (int i : v.inliers)
        tp += s.isInlier[i];
    EXPECT_GE(tp, 57);
    // Lowe's half-bin tolerance (about 40 px here) lets the odd outlier in: sub-pixel, not exact.
    EXPECT_LT(meanTransferError(v.transform, S, s.trainSize), 1.0);
}

TEST(Recog3D_AffineHoughVerifier, probability_grows_with_support)
{
    const Matx33d S = Matx33d::eye();
    Ptr<AffineHoughVerifier> ver = AffineHoughVerifier::create();
    double last = -1e300;
    for (int n : { 3, 5, 10, 20 })
    {
        const PlaneScene s = makePlaneScene(S, n, 0, 5);
        std::vector<int> all;
        for (int i = 0; i < n; i++)
            all.push_back(i);
        const Verification v = ver->verify(s.query, s.train, s.matches, all, s.trainSize, s.querySize, 0.05);
        ASSERT_EQ(n, v.numInliers);
        EXPECT_GT(v.score, last);
        last = v.score;
    }
}

TEST(Recog3D_AffineHoughVerifier, bad_input)
{
    Ptr<AffineHoughVerifier> ver = AffineHoughVerifier::create();
    const PlaneScene s = makePlaneScene(Matx33d::eye(), 2, 0, 1);
    EXPECT_EQ(VERIFY_REJECT, ver->verify(s.query, s.train, s.matches, { 0, 1 }, Size(640, 480), Size()).decision);
    EXPECT_THROW(ver->verify(s.query, s.train, { DMatch(5, 0, 0, 0.f) }, { 0 }, Size(640, 480), Size()), cv::Exception);
    EXPECT_THROW(AffineHoughVerifier::create(2), cv::Exception);
}

}} // namespace
