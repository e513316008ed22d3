// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

//! A similarity (scale 0.8, 0.5 rad), 60 true matches among 120 wrong ones, and its Hough clusters.
const Matx33d kSimilarity(0.8 * std::cos(0.5), -0.8 * std::sin(0.5), 150, 0.8 * std::sin(0.5), 0.8 * std::cos(0.5), 90,
                          0, 0, 1);

PlaneScene similarityScene(std::vector<HoughCluster>& clusters)
{
    const PlaneScene s = makePlaneScene(kSimilarity, 60, 120, 11, 1.0, Size(400, 300), Size(640, 480));
    SimilarityHough::create()->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    return s;
}

TEST(Recog3D_AffineHoughVerifier, recovers_similarity_among_outliers)
{
    std::vector<HoughCluster> clusters;
    const PlaneScene s = similarityScene(clusters);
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
    EXPECT_LT(meanTransferError(v.transform, kSimilarity, s.trainSize), 1.0);
}

// A mirror image is no pose of a view: matches that agree only with an orientation-reversing
// affinity are rejected, however many. Here x is flipped and scaled by 0.6, y scaled by 1.4:
// the affinity's mean rotation is 0 and its scale sqrt(0.84), and every match's orientation
// and scale agree with those.
TEST(Recog3D_AffineHoughVerifier, mirrored_view_is_rejected)
{
    const Matx33d mirror(-0.6, 0, 500, 0, 1.4, 40, 0, 0, 1);
    PlaneScene s = makePlaneScene(mirror, 20, 0, 6, 0.);
    for (const DMatch& m : s.matches)
    {
        s.query[m.queryIdx].angle = s.train[m.trainIdx].angle;
        s.query[m.queryIdx].size = s.train[m.trainIdx].size * (float)std::sqrt(0.84);
    }
    std::vector<int> all(s.matches.size());
    for (size_t i = 0; i < all.size(); i++)
        all[i] = (int)i;
    const Verification v = AffineHoughVerifier::create()->verify(s.query, s.train, s.matches, all, s.trainSize,
                                                                 s.querySize, 0.05);
    EXPECT_EQ(VERIFY_REJECT, v.decision);
    EXPECT_EQ(0, v.numInliers);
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

/** evaluate() is verify()'s decision for a transform fitted elsewhere: on verify()'s own
affinity it gives the same bits; on a homography its score grows with the inliers and falls
with the view's other keypoints that the homography maps into the query. */
TEST(Recog3D_AffineHoughVerifier, evaluate_is_lowes_model_of_any_transform)
{
    std::vector<HoughCluster> clusters;
    const PlaneScene s = similarityScene(clusters);
    ASSERT_FALSE(clusters.empty());
    Ptr<AffineHoughVerifier> ver = AffineHoughVerifier::create();
    const Verification v = ver->verify(s.query, s.train, s.matches, clusters[0].matches, s.trainSize, s.querySize, 0.3);
    ASSERT_EQ(VERIFY_ACCEPT, v.decision);
    const Verification e = ver->evaluate(s.query, s.train, v.transform, v.numInliers, s.trainSize, s.querySize, 0.3);
    EXPECT_EQ(v.decision, e.decision);
    EXPECT_EQ(v.score, e.score);
    EXPECT_EQ(v.probability, e.probability);
    EXPECT_EQ(v.inlierFraction, e.inlierFraction);
    EXPECT_TRUE(e.inliers.empty());

    const Matx33d H = orbitPlaneHomography(30.);
    const PlaneScene p = makePlaneScene(H, 80, 40, 12);
    double last = -DBL_MAX;
    for (int k : { 5, 10, 20, 40, 80 })
    {
        const Verification h = ver->evaluate(p.query, p.train, H, k, p.trainSize, p.querySize, 0.5);
        EXPECT_GT(h.score, last) << k;
        EXPECT_EQ(k, h.numInliers);
        last = h.score;
    }
    EXPECT_EQ(VERIFY_ACCEPT, ver->evaluate(p.query, p.train, H, 80, p.trainSize, p.querySize, 0.5).decision);
    // A view with more keypoints mapped into the query explains the same inliers less well.
    std::vector<KeyPoint> moreTrain = p.train;
    for (int i = 0; i < 400; i++)
        moreTrain.push_back(KeyPoint(Point2f((float)(i % 20) * 30.f + 10.f, (float)(i / 20) * 22.f + 10.f), 5.f));
    EXPECT_LT(ver->evaluate(p.query, moreTrain, H, 40, p.trainSize, p.querySize, 0.5).score,
              ver->evaluate(p.query, p.train, H, 40, p.trainSize, p.querySize, 0.5).score);
    // Non-finite, singular or unsupported transforms are rejected, not scored.
    Matx33d bad = H;
    bad(0, 0) = std::nan("");
    EXPECT_EQ(VERIFY_REJECT, ver->evaluate(p.query, p.train, bad, 40, p.trainSize, p.querySize).decision);
    EXPECT_EQ(0., ver->evaluate(p.query, p.train, bad, 40, p.trainSize, p.querySize).score);
    EXPECT_EQ(VERIFY_REJECT, ver->evaluate(p.query, p.train, Matx33d::zeros(), 40, p.trainSize, p.querySize).decision);
    EXPECT_EQ(VERIFY_REJECT, ver->evaluate(p.query, p.train, H, 0, p.trainSize, p.querySize).decision);
    EXPECT_THROW(ver->evaluate(p.query, p.train, H, -1, p.trainSize, p.querySize), cv::Exception);
}

// The tolerances are half of the bins of the Hough transform the clusters come from, read at each
// call: a wider orientation bin makes an accidental agreement likelier, so the same support
// scores lower. A verifier with a Hough of its own keeps the default bins.
TEST(Recog3D_AffineHoughVerifier, tolerances_follow_the_hough_bins)
{
    std::vector<HoughCluster> clusters;
    const PlaneScene s = similarityScene(clusters);
    const Ptr<SimilarityHough> hough = SimilarityHough::create();
    const Ptr<AffineHoughVerifier> shared = AffineHoughVerifier::create(3, 0.98, 0.01, 10, hough);
    const Ptr<AffineHoughVerifier> own = AffineHoughVerifier::create();
    EXPECT_EQ(hough, shared->getHough());
    const double before = shared->evaluate(s.query, s.train, kSimilarity, 20, s.trainSize, s.querySize).score;
    EXPECT_EQ(before, own->evaluate(s.query, s.train, kSimilarity, 20, s.trainSize, s.querySize).score);
    hough->setOrientationBin(45);
    const double wider = shared->evaluate(s.query, s.train, kSimilarity, 20, s.trainSize, s.querySize).score;
    EXPECT_LT(wider, before);
    EXPECT_EQ(before, own->evaluate(s.query, s.train, kSimilarity, 20, s.trainSize, s.querySize).score);
    hough->setLocationBin(0.5);
    EXPECT_LT(shared->evaluate(s.query, s.train, kSimilarity, 20, s.trainSize, s.querySize).score, wider);
    EXPECT_THROW(shared->setHough(Ptr<SimilarityHough>()), cv::Exception);
}

TEST(Recog3D_AffineHoughVerifier, bad_input)
{
    Ptr<AffineHoughVerifier> ver = AffineHoughVerifier::create();
    const PlaneScene s = makePlaneScene(Matx33d::eye(), 2, 0, 1);
    EXPECT_EQ(VERIFY_REJECT, ver->verify(s.query, s.train, s.matches, { 0, 1 }, Size(640, 480), Size()).decision);
    EXPECT_THROW(ver->verify(s.query, s.train, { DMatch(5, 0, 0, 0.f) }, { 0 }, Size(640, 480), Size()), cv::Exception);
    EXPECT_THROW(AffineHoughVerifier::create(2), cv::Exception);
    // A view size whose area overflows int (a model file's; found by fuzz_model_load): a
    // normal result, no signed overflow under UBSan.
    const PlaneScene big = makePlaneScene(Matx33d::eye(), 30, 0, 2);
    std::vector<int> all(big.matches.size());
    for (size_t i = 0; i < all.size(); i++)
        all[i] = (int)i;
    const Verification v = ver->verify(big.query, big.train, big.matches, all, Size(1995896566, 120), big.querySize);
    EXPECT_TRUE(v.decision == VERIFY_REJECT || v.decision == VERIFY_ACCEPT);
}

}} // namespace
