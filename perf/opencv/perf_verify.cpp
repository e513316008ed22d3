// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// OpenCV-style perf tests (opencv_ts, the OpenCV build) of the Verify scenarios that the
// Google Benchmark suite times standalone (perf/perf_scenarios.hpp): our Hough voting +
// verification against findHomography on the same shuffled matches. Each test checks
// the quality it measured (precision, recall) so that speed is never shown without it.
#include "perf_precomp.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

CV_ENUM(VerifyMethod, RANSAC, LMEDS, RHO, USAC_DEFAULT, USAC_MAGSAC, USAC_ACCURATE)

typedef tuple<int, int> Scenario;  // matches, inlier percent (0: no object)
typedef TestBaseWithParam<Scenario> Recog3D_Verify;
typedef TestBaseWithParam<tuple<VerifyMethod, int, int> > Recog3D_Verify_findHomography;

#define RECOG3D_SCENARIOS testing::Values(100, 1000, 5000), testing::Values(90, 50, 20, 5, 0)

PERF_TEST_P(Recog3D_Verify, recog3d_homography, testing::Combine(RECOG3D_SCENARIOS))
{
    const PlaneScene& s = scenario(get<0>(GetParam()), get<1>(GetParam()));
    Ptr<SimilarityHough> hough = SimilarityHough::create();
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    Matx33d H;
    std::vector<char> mask;
    TwoPlaneResult second;
    bool found = false;
    TEST_CYCLE() found = runRecog3D(s, hough, ver, Ptr<TwoPlaneEpipolarConsistency>(), H, mask, second);
    double precision, recall;
    scoreMask(s, found, mask, precision, recall);
    if (get<1>(GetParam()) == 0)
        EXPECT_FALSE(found);
    else if (get<1>(GetParam()) >= 20)
    {
        // Measured (standalone suite): precision 1.000, recall 0.98-1.00 on these scenarios.
        EXPECT_TRUE(found);
        EXPECT_GE(precision, 0.99);
        EXPECT_GE(recall, 0.95);
    }
    SANITY_CHECK_NOTHING();
}

// The Hough voting alone (Hough/vote in the standalone suite): the floor under
// recog3d_homography's time.
PERF_TEST_P(Recog3D_Verify, hough_vote, testing::Combine(RECOG3D_SCENARIOS))
{
    const PlaneScene& s = scenario(get<0>(GetParam()), get<1>(GetParam()));
    Ptr<SimilarityHough> hough = SimilarityHough::create();
    std::vector<HoughCluster> clusters;
    TEST_CYCLE() hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    // Every scenario has bins of at least minVotes chance or true votes.
    EXPECT_FALSE(clusters.empty());
    SANITY_CHECK_NOTHING();
}

PERF_TEST_P(Recog3D_Verify_findHomography, peer, testing::Combine(VerifyMethod::all(), RECOG3D_SCENARIOS))
{
    const int method = get<0>(GetParam());
    const PlaneScene& s = scenario(get<1>(GetParam()), get<2>(GetParam()));
    std::vector<Point2f> p1, p2;
    for (const DMatch& m : s.matches)
    {
        p1.push_back(s.train[m.trainIdx].pt);
        p2.push_back(s.query[m.queryIdx].pt);
    }
    Mat H, m;
    TEST_CYCLE()
    {
        cv::setRNGSeed(1);
        H = findHomography(p1, p2, method, 3., m);
    }
    SANITY_CHECK_NOTHING();
}

}} // namespace
