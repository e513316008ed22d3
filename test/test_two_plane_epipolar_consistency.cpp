// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"
#include "../src/geometry.hpp"
#include "../src/two_plane.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

Matx33d skewOf(const Vec3d& a) { return Matx33d(0, -a[2], a[1], a[2], 0, -a[0], -a[1], a[0], 0); }

struct TwoPlaneGeometry
{
    Matx33d K, R, H1, H2, F;
    Vec3d t, n1, n2;
    double d1, d2;
    std::vector<Point2d> p1, p2;  // points of both planes, image 1 and image 2
};

//! Random rigid motion and two random planes in front of camera 1, `perPlane` points on each.
TwoPlaneGeometry randomGeometry(RNG& rng, int perPlane = 20)
{
    TwoPlaneGeometry g;
    const Size size(640, 480);
    g.K = intrinsics(rng.uniform(400., 900.), size);
    Matx33d R;
    Vec3d t;
    orbitCamera(rng.uniform(-40., 40.), rng.uniform(3., 6.), R, t, rng.uniform(-15., 15.));
    g.R = R;
    g.t = t;
    g.n1 = Vec3d(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3), 1);
    g.n2 = Vec3d(rng.uniform(-1., 1.), rng.uniform(-0.5, 0.5), 0.6);
    g.n1 *= 1. / cv::norm(g.n1);
    g.n2 *= 1. / cv::norm(g.n2);
    g.d1 = rng.uniform(3., 6.);
    g.d2 = rng.uniform(3., 6.);
    g.H1 = planeHomography(g.K, g.K, R, t, g.n1, g.d1);
    g.H2 = planeHomography(g.K, g.K, R, t, g.n2, g.d2);
    const Matx33d Ki = g.K.inv();
    g.F = Ki.t() * skewOf(t) * R * Ki;
    g.F *= 1. / cv::norm(g.F);
    for (int k = 0; k < 2; k++)
        for (int i = 0; i < perPlane; i++)
        {
            const Point2d a(rng.uniform(0., 639.), rng.uniform(0., 479.));
            g.p1.push_back(a);
            g.p2.push_back(mapPoint(k == 0 ? g.H1 : g.H2, a));
        }
    return g;
}

double distanceUpToScale(const Matx33d& A, const Matx33d& B)
{
    const Matx33d a = A * (1. / cv::norm(A)), b = B * (1. / cv::norm(B));
    return std::min(cv::norm(a - b), cv::norm(a + b));
}

//! A HomographyHoughVerifier that counts its verify() calls and hands them to a real one.
class CountingVerifier CV_FINAL : public HomographyHoughVerifier
{
public:
    Ptr<HomographyHoughVerifier> inner = HomographyHoughVerifier::create();
    mutable int calls = 0;
    mutable std::vector<DMatch> lastPool;  // the matches of the last call
    Verification verify(const std::vector<KeyPoint>& q, const std::vector<KeyPoint>& t, const std::vector<DMatch>& m,
                        const std::vector<int>& seed, const Matx33d& seedTransform, Size trainSize,
                        Size querySize) const CV_OVERRIDE
    {
        calls++;
        lastPool = m;
        return inner->verify(q, t, m, seed, seedTransform, trainSize, querySize);
    }
    double getSigma() const CV_OVERRIDE { return inner->getSigma(); }
    void setSigma(double v) CV_OVERRIDE { inner->setSigma(v); }
    double getInlierThreshold() const CV_OVERRIDE { return inner->getInlierThreshold(); }
    void setInlierThreshold(double v) CV_OVERRIDE { inner->setInlierThreshold(v); }
    double getScaleTolerance() const CV_OVERRIDE { return inner->getScaleTolerance(); }
    void setScaleTolerance(double v) CV_OVERRIDE { inner->setScaleTolerance(v); }
    double getOrientationTolerance() const CV_OVERRIDE { return inner->getOrientationTolerance(); }
    void setOrientationTolerance(double v) CV_OVERRIDE { inner->setOrientationTolerance(v); }
    int getMinInliers() const CV_OVERRIDE { return inner->getMinInliers(); }
    void setMinInliers(int v) CV_OVERRIDE { inner->setMinInliers(v); }
    double getAcceptFraction() const CV_OVERRIDE { return inner->getAcceptFraction(); }
    void setAcceptFraction(double v) CV_OVERRIDE { inner->setAcceptFraction(v); }
    int getMaxIterations() const CV_OVERRIDE { return inner->getMaxIterations(); }
    void setMaxIterations(int v) CV_OVERRIDE { inner->setMaxIterations(v); }
    int getMaxFitIterations() const CV_OVERRIDE { return inner->getMaxFitIterations(); }
    void setMaxFitIterations(int v) CV_OVERRIDE { inner->setMaxFitIterations(v); }
    double getMaxScaleChange() const CV_OVERRIDE { return inner->getMaxScaleChange(); }
    void setMaxScaleChange(double v) CV_OVERRIDE { inner->setMaxScaleChange(v); }
    int getRestartSupport() const CV_OVERRIDE { return inner->getRestartSupport(); }
    void setRestartSupport(int v) CV_OVERRIDE { inner->setRestartSupport(v); }
    int getMinVisible() const CV_OVERRIDE { return inner->getMinVisible(); }
    void setMinVisible(int v) CV_OVERRIDE { inner->setMinVisible(v); }
};

// A candidate whose seed repeats an earlier one's is not verified again, but counts
// against maxSecondClusters; the answer is the one without the repeats.
TEST(Recog3D_TwoPlaneEpipolarConsistency, repeated_candidate_seeds_are_verified_once)
{
    // One plane and outliers: no second plane, so every candidate is verified until the cap.
    Matx33d R;
    Vec3d t;
    orbitCamera(30., 3., R, t, 5.);
    const Size size(640, 480);
    const PlaneScene s = makePlaneScene(planeHomography(intrinsics(600, size), intrinsics(600, size), R, t,
                                                        Vec3d(0, 0, 1), 3.),
                                        200, 200, 72);
    Ptr<SimilarityHough> hough = SimilarityHough::create();
    std::vector<HoughCluster> clusters;
    hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    ASSERT_FALSE(clusters.empty());
    Ptr<CountingVerifier> ver = makePtr<CountingVerifier>();
    const Verification first = ver->verify(s.query, s.train, s.matches, clusters[0].matches, Matx33d::zeros(),
                                           s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, first.decision);
    // Candidates of six outliers each, every one listed twice in a row.
    RNG rng(73);
    std::vector<int> outliers;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (!s.isInlier[i])
            outliers.push_back((int)i);
    std::vector<std::vector<int> > once, twice;
    for (int c = 0; c < 4; c++)
    {
        std::vector<int> seed;
        for (int k = 0; k < 6; k++)
            seed.push_back(outliers[rng.uniform(0, (int)outliers.size())]);
        std::sort(seed.begin(), seed.end());
        seed.erase(std::unique(seed.begin(), seed.end()), seed.end());
        once.push_back(seed);
        twice.push_back(seed);
        twice.push_back(seed);
    }
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    tp->setMaxSecondClusters(100);
    ver->calls = 0;
    const TwoPlaneResult a = tp->verify(s.query, s.train, s.matches, first, once, ver, s.trainSize, s.querySize);
    const int callsOnce = ver->calls;
    ver->calls = 0;
    const TwoPlaneResult b = tp->verify(s.query, s.train, s.matches, first, twice, ver, s.trainSize, s.querySize);
    EXPECT_EQ(callsOnce, ver->calls);
    EXPECT_GT(callsOnce, 1) << "the test needs more than one verified candidate";
    EXPECT_EQ(a.decision, b.decision);
    EXPECT_EQ(a.inliers2, b.inliers2);
    EXPECT_EQ(0, std::memcmp(a.F.val, b.F.val, sizeof(a.F.val)));
    // The repeats count as tried: with a cap of 2, only the first candidate is verified (and,
    // without the robust seed, nothing else).
    tp->setMaxSecondClusters(2);
    tp->setRobustSecondSeed(false);
    ver->calls = 0;
    tp->verify(s.query, s.train, s.matches, first, twice, ver, s.trainSize, s.querySize);
    EXPECT_EQ(1, ver->calls);
}

//! The masking test: whether p is within `radius` of any of `points`.
bool anyWithinByScan(const std::vector<Point2d>& points, double radius, const Point2d& p)
{
    for (const Point2d& q : points)
        if ((p - q).dot(p - q) <= radius * radius)
            return true;
    return false;
}

// The second homography is searched among the matches farther than maskRadius from
// every H1 inlier in both images: the pool handed to the verifier is exactly those, in
// their order.
TEST(Recog3D_TwoPlaneEpipolarConsistency, second_search_masks_the_first_inliers_in_both_images)
{
    const PlaneScene s = makePlaneScene(orbitPlaneHomography(30.), 300, 300, 74);
    Ptr<SimilarityHough> hough = SimilarityHough::create();
    std::vector<HoughCluster> clusters;
    hough->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    ASSERT_GE(clusters.size(), 2u);
    Ptr<CountingVerifier> ver = makePtr<CountingVerifier>();
    const Verification first = ver->verify(s.query, s.train, s.matches, clusters[0].matches, Matx33d::zeros(),
                                           s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, first.decision);
    std::vector<int> all(s.matches.size());
    for (size_t i = 0; i < all.size(); i++)
        all[i] = (int)i;
    std::vector<Point2d> in1, in2;
    for (int i : first.inliers)
    {
        in1.push_back(Point2d(s.train[s.matches[i].trainIdx].pt));
        in2.push_back(Point2d(s.query[s.matches[i].queryIdx].pt));
    }
    for (double radius : { 0., 2., 12. })
    {
        Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
        tp->setMaskRadius(radius);
        tp->setMaxSecondClusters(1);
        ver->lastPool.clear();
        tp->verify(s.query, s.train, s.matches, first, { all }, ver, s.trainSize, s.querySize);
        std::vector<DMatch> expected;
        for (const DMatch& m : s.matches)
            if (!anyWithinByScan(in1, radius, Point2d(s.train[m.trainIdx].pt)) &&
                !anyWithinByScan(in2, radius, Point2d(s.query[m.queryIdx].pt)))
                expected.push_back(m);
        ASSERT_EQ(expected.size(), ver->lastPool.size()) << "maskRadius " << radius;
        for (size_t k = 0; k < expected.size(); k++)
            ASSERT_TRUE(expected[k].queryIdx == ver->lastPool[k].queryIdx &&
                        expected[k].trainIdx == ver->lastPool[k].trainIdx);
        // Radius 0 masks the inliers themselves; a larger one masks more.
        EXPECT_LE(expected.size(), s.matches.size() - first.inliers.size());
        if (radius == 12.)
        {
            EXPECT_LT(expected.size(), s.matches.size() - first.inliers.size());
        }
    }
}

/** When no further Hough bin holds the second plane, the robust second seed (USAC_FAST on
the matches left after masking H1) finds it: a box corner whose only candidate list is empty. */
TEST(Recog3D_TwoPlaneEpipolarConsistency, robust_second_seed_finds_the_plane_no_bin_holds)
{
    const TwoPlaneScene s = makeBoxCornerScene(800, 60, 91);
    std::vector<int> planeA;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (s.isInlier[i] && s.train[s.matches[i].trainIdx].pt.x < 320.f)
            planeA.push_back((int)i);
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    const Verification first =
        ver->verify(s.query, s.train, s.matches, planeA, s.H, s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, first.decision);
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    EXPECT_TRUE(tp->getRobustSecondSeed());
    const TwoPlaneResult found = tp->verify(s.query, s.train, s.matches, first, {}, ver, s.trainSize, s.querySize);
    ASSERT_EQ(TWO_PLANE_CONSISTENT, found.decision);
    int onB = 0;
    for (int i : found.inliers2)
        onB += s.isInlier[i] && s.train[s.matches[i].trainIdx].pt.x >= 320.f;
    std::cout << "robust second seed: H2 with " << found.inliers2.size() << " inliers, " << onB
              << " on plane B; Eq. 7 " << found.consistencyError << std::endl;
    EXPECT_GE(onB, 200);  // of 240 plane-B inliers
    EXPECT_GE(onB, (int)found.inliers2.size() - 2);
    // H2 is plane B's homography where plane B is.
    double err = 0;
    for (int i : found.inliers2)
    {
        const Point2d p(s.train[s.matches[i].trainIdx].pt);
        err += cv::norm(mapPoint(found.H2, p) - mapPoint(s.H2, p));
    }
    EXPECT_LT(err / found.inliers2.size(), 0.5);
    tp->setRobustSecondSeed(false);
    const TwoPlaneResult none = tp->verify(s.query, s.train, s.matches, first, {}, ver, s.trainSize, s.querySize);
    EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, none.decision);
    EXPECT_EQ(TWO_PLANE_NO_SECOND, none.flags);
    EXPECT_FALSE(throughFileStorage(tp, TwoPlaneEpipolarConsistency::create())->getRobustSecondSeed());

    // Plane B as a candidate cluster finds it too; with maxSecondClusters 0 no candidate is
    // tried, so only the robust seed can, and with that off the search does nothing.
    std::vector<int> planeB;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (s.isInlier[i] && s.train[s.matches[i].trainIdx].pt.x >= 320.f)
            planeB.push_back((int)i);
    const TwoPlaneResult fromBin =
        tp->verify(s.query, s.train, s.matches, first, { planeB }, ver, s.trainSize, s.querySize);
    EXPECT_EQ(TWO_PLANE_CONSISTENT, fromBin.decision);
    tp->setMaxSecondClusters(0);
    const TwoPlaneResult off =
        tp->verify(s.query, s.train, s.matches, first, { planeB }, ver, s.trainSize, s.querySize);
    EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, off.decision);
    EXPECT_EQ(TWO_PLANE_NO_SECOND, off.flags);
    EXPECT_EQ(0, off.secondSeeds);
    tp->setRobustSecondSeed(true);
    const TwoPlaneResult robustOnly =
        tp->verify(s.query, s.train, s.matches, first, { planeB }, ver, s.trainSize, s.querySize);
    EXPECT_EQ(TWO_PLANE_CONSISTENT, robustOnly.decision);
    EXPECT_EQ(1, robustOnly.secondSeeds);
}

TEST(Recog3D_TwoPlaneEpipolarConsistency, exact_geometry_recovers_F)
{
    RNG rng(2024);
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    tp->setMinEigenGap(1e-6);  // noise-free: even a small eigen-gap is well conditioned
    for (int trial = 0; trial < 50; trial++)
    {
        const TwoPlaneGeometry g = randomGeometry(rng);
        const TwoPlaneResult r = tp->evaluate(g.H1, g.H2, g.p1, g.p2);
        ASSERT_EQ(TWO_PLANE_CONSISTENT, r.decision) << "trial " << trial << " flags " << r.flags;
        EXPECT_LT(distanceUpToScale(r.F, g.F), 1e-9) << "trial " << trial;
        EXPECT_LT(r.consistencyError, 1e-9) << "trial " << trial;
        EXPECT_LT(r.sampsonError, 1e-6);
        // The epipoles are F's null vectors.
        EXPECT_LT(cv::norm(r.F * r.epipole1), 1e-9);
        EXPECT_LT(cv::norm(r.F.t() * r.epipole2), 1e-9);
    }
}

// Guards against testing each H against the F built from itself: that error is 0
// for any pair, whereas Eq. 7 must see an inconsistent pair.
TEST(Recog3D_TwoPlaneEpipolarConsistency, each_homography_is_tested_against_the_other)
{
    RNG rng(5);
    const TwoPlaneGeometry a = randomGeometry(rng), b = randomGeometry(rng);
    // H2 from another rigid motion: no single F induces both.
    const Matx33d H1 = a.H1, H2 = b.H2;
    // The self-test (H1 against [H1 e]x H1) is zero for any e:
    const Vec3d e(0.3, -0.2, 1.);
    const Matx33d Fself = skewOf(H1 * e) * H1;
    EXPECT_LT(cv::norm(H1.t() * Fself + Fself.t() * H1), 1e-9 * cv::norm(H1) * cv::norm(Fself));
    const TwoPlaneResult r = TwoPlaneEpipolarConsistency::create()->evaluate(H1, H2, a.p1, b.p2);
    EXPECT_GT(r.consistencyError, 1e-2);
    EXPECT_EQ(TWO_PLANE_INCONSISTENT, r.decision);
}

//! Homography fitted (DLT, least squares) to points of a plane with pixel noise.
Matx33d noisyHomography(const Matx33d& H, RNG& rng, double noisePx, int n = 40)
{
    std::vector<Point2f> a, b;
    RNG noise = noiseGenerator(rng.next());
    for (int i = 0; i < n; i++)
    {
        const Point2d p(rng.uniform(0., 639.), rng.uniform(0., 479.));
        const Point2d q = mapPoint(H, p);
        a.push_back(Point2f((float)p.x, (float)p.y));
        b.push_back(Point2f((float)(q.x + noise.gaussian(noisePx)), (float)(q.y + noise.gaussian(noisePx))));
    }
    return Matx33d(findHomography(a, b, 0));
}

TEST(Recog3D_TwoPlaneEpipolarConsistency, error_grows_monotonically_with_noise)
{
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    double last = 0;
    for (double noise : { 0.01, 0.1, 0.3, 1.0 })
    {
        RNG rng(99);
        std::vector<double> errors;
        for (int trial = 0; trial < 60; trial++)
        {
            const TwoPlaneGeometry g = randomGeometry(rng);
            const TwoPlaneResult r =
                tp->evaluate(noisyHomography(g.H1, rng, noise), noisyHomography(g.H2, rng, noise), g.p1, g.p2);
            if (r.consistencyError >= 0)
                errors.push_back(r.consistencyError);
        }
        // Nearly every pair gives an error (measured: 53, 52, 50 and 51 of 60).
        ASSERT_GE(errors.size(), 45u);
        std::sort(errors.begin(), errors.end());
        const double median = errors[errors.size() / 2];
        EXPECT_GT(median, last) << "noise " << noise;
        last = median;
        EXPECT_LT(median, tp->getMaxError()) << "noise " << noise;
    }
}

// 1000 seeded trials: consistent pairs (one motion, 0.5 px fitting noise) against
// inconsistent pairs (the second plane seen under another motion). The error alone
// must separate them: ROC AUC >= 0.99.
TEST(Recog3D_TwoPlaneEpipolarConsistency, separates_consistent_from_inconsistent)
{
    RNG rng(31337);
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    std::vector<double> pos, neg;
    int acceptedPos = 0, acceptedNeg = 0, flagged = 0;
    for (int trial = 0; trial < 1000; trial++)
    {
        const TwoPlaneGeometry g = randomGeometry(rng);
        const bool consistent = trial % 2 == 0;
        Matx33d H2 = g.H2;
        if (!consistent)
        {
            TwoPlaneGeometry other = g;
            Matx33d R;
            Vec3d t;
            orbitCamera(rng.uniform(-40., 40.), rng.uniform(3., 6.), R, t, rng.uniform(-15., 15.));
            H2 = planeHomography(g.K, g.K, R, t, g.n2, g.d2);
        }
        std::vector<Point2d> q2(g.p2);
        for (size_t i = g.p1.size() / 2; i < g.p1.size(); i++)
            q2[i] = mapPoint(H2, g.p1[i]);
        const TwoPlaneResult r =
            tp->evaluate(noisyHomography(g.H1, rng, 0.5), noisyHomography(H2, rng, 0.5), g.p1, q2);

        if (r.consistencyError < 0)
        {
            flagged++;  // ill-conditioned: Eq. 7 is not defined, neither accepted nor rejected
            continue;
        }
        (consistent ? pos : neg).push_back(r.consistencyError);
        (consistent ? acceptedPos : acceptedNeg) += r.decision == TWO_PLANE_CONSISTENT;
    }
    // AUC = P(error of a consistent pair < error of an inconsistent pair).
    double wins = 0;
    for (double p : pos)
        for (double n : neg)
            wins += p < n ? 1. : p == n ? 0.5 : 0.;
    const double auc = wins / (pos.size() * neg.size());
    std::cout << "two-plane AUC " << auc << " over " << pos.size() << " consistent / " << neg.size()
              << " inconsistent pairs (" << flagged << " flagged no-3D-evidence); accepted " << acceptedPos
              << " consistent, " << acceptedNeg << " inconsistent" << std::endl;
    EXPECT_GE(auc, 0.99);
    EXPECT_LE(flagged, 100);
    EXPECT_LE(acceptedNeg, 2);
    EXPECT_GE(acceptedPos, 400);
}

/** Eq. 7 of any two homographies shrinks with their parallax: near the identity (A2 = I,
A1 = I + d D, D random with unit norm) it passes maxError for most pairs whatever their
geometry (measured on these pairs: 437 of 542 evaluated at d = 0.03, 285 of 801 at d = 0.05,
58 of 938 at d = 0.1). The relative error rejects them; true two-plane pairs at small parallax
(a second plane a few degrees from the first) stay consistent. */
TEST(Recog3D_TwoPlaneEpipolarConsistency, near_identity_pairs_do_not_pass_for_free)
{
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    for (double d : { 0.03, 0.05, 0.1 })
    {
        RNG rng(7);
        int evaluated = 0, underMaxError = 0, consistent = 0;
        for (int trial = 0; trial < 1000; trial++)
        {
            Matx33d D;
            for (int i = 0; i < 9; i++)
                D.val[i] = rng.gaussian(1);
            D *= 1. / cv::norm(D);
            const Matx33d A1 = Matx33d::eye() + d * D, A2 = Matx33d::eye();
            std::vector<Point2d> p1, p2;
            for (int i = 0; i < 40; i++)
            {
                const Point2d a(rng.uniform(-1., 1.), rng.uniform(-1., 1.));
                p1.push_back(a);
                p2.push_back(mapPoint(i < 20 ? A1 : A2, a));
            }
            const TwoPlaneResult r = tp->evaluate(A1, A2, p1, p2);
            if (r.consistencyError < 0)
                continue;
            evaluated++;
            underMaxError += r.consistencyError <= tp->getMaxError();
            consistent += r.decision == TWO_PLANE_CONSISTENT;
            EXPECT_NEAR(r.relativeError, r.consistencyError / r.parallax, 1e-12);
        }
        std::cout << "d = " << d << ": " << evaluated << " evaluated, " << underMaxError << " under maxError, "
                  << consistent << " consistent" << std::endl;
        ASSERT_GE(evaluated, 500);
        // Measured: 58 of 542, 74 of 801, 48 of 938 (maxRelativeError 0.3 is the 10th percentile
        // of these pairs' relative errors at every d).
        EXPECT_LE(consistent, evaluated / 8) << "d = " << d;
    }
    RNG rng(5);
    int evaluated = 0, consistent = 0;
    for (int trial = 0; trial < 500; trial++)
    {
        const Matx33d K = intrinsics(700, Size(640, 480));
        Matx33d R;
        Vec3d t;
        orbitCamera(rng.uniform(-30., 30.), 4., R, t, 5.);
        const Vec3d n1(0, 0, 1);
        Vec3d tilt(rng.uniform(-1., 1.), rng.uniform(-1., 1.), 0);
        Vec3d n2 = n1 + 0.1 * tilt * (1. / cv::norm(tilt));
        n2 *= 1. / cv::norm(n2);
        const Matx33d H1 = planeHomography(K, K, R, t, n1, 4.);
        const Matx33d H2 = planeHomography(K, K, R, t, n2, 4. * (1. + rng.uniform(-0.1, 0.1)));
        std::vector<Point2d> p1, p2;
        for (int i = 0; i < 40; i++)
        {
            const Point2d a(rng.uniform(0., 639.), rng.uniform(0., 479.));
            p1.push_back(a);
            p2.push_back(mapPoint(i < 20 ? H1 : H2, a));
        }
        const TwoPlaneResult r = tp->evaluate(noisyHomography(H1, rng, 0.3), noisyHomography(H2, rng, 0.3), p1, p2);
        if (r.consistencyError < 0)
            continue;  // too close to one plane: no 3D evidence, neither way
        evaluated++;
        consistent += r.decision == TWO_PLANE_CONSISTENT;
        EXPECT_LT(r.parallax, 0.35);
    }
    std::cout << "small parallax: " << consistent << " of " << evaluated << " consistent" << std::endl;
    ASSERT_GE(evaluated, 150);  // measured 211
    EXPECT_EQ(evaluated, consistent);
}

/** Without points, a grid over the view stands in for them: the errors are normalised as with
points, not measured in raw pixel coordinates (where the relative error of these pairs was 20
times smaller at the median). */
TEST(Recog3D_TwoPlaneEpipolarConsistency, evaluate_without_points_normalises_over_the_view)
{
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    RNG rng(31337);
    std::vector<double> ratio;
    int sameDecision = 0, n = 0;
    for (int trial = 0; trial < 200; trial++)
    {
        const TwoPlaneGeometry g = randomGeometry(rng);
        const Matx33d H1 = noisyHomography(g.H1, rng, 0.5), H2 = noisyHomography(g.H2, rng, 0.5);
        const TwoPlaneResult withPoints = tp->evaluate(H1, H2, g.p1, g.p2);
        const TwoPlaneResult grid = tp->evaluate(H1, H2, noArray(), noArray(), Size(640, 480));
        if (withPoints.relativeError < 0 || grid.relativeError < 0)
            continue;
        n++;
        ratio.push_back(grid.relativeError / withPoints.relativeError);
        sameDecision += grid.decision == withPoints.decision;
        EXPECT_GE(grid.sampsonError, 0.);
        EXPECT_GE(grid.parallaxPx, 0.);
    }
    ASSERT_GE(n, 150);
    std::sort(ratio.begin(), ratio.end());
    std::cout << "grid / points relative error: median " << ratio[n / 2] << ", 10% " << ratio[n / 10] << ", 90% "
              << ratio[n * 9 / 10] << "; same decision " << sameDecision << " of " << n << std::endl;
    EXPECT_GT(ratio[n / 2], 0.5);
    EXPECT_LT(ratio[n / 2], 2.);
    EXPECT_GE(sameDecision, n * 95 / 100);
    // No points and no size: the coordinates as given, and no point statistics.
    const TwoPlaneResult raw = tp->evaluate(orbitPlaneHomography(20.), orbitPlaneHomography(30.));
    EXPECT_EQ(-1., raw.sampsonError);
    EXPECT_EQ(-1., raw.parallaxPx);
}

TEST(Recog3D_TwoPlaneEpipolarConsistency, bad_input_is_flagged)
{
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    const Matx33d H(1.1, 0.1, 5, -0.05, 0.9, 3, 1e-4, 2e-4, 1);
    TwoPlaneResult r = tp->evaluate(H, H);
    EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, r.decision);
    EXPECT_TRUE(r.flags & TWO_PLANE_SAME_PLANE);
    r = tp->evaluate(H, 2.5 * H);  // the same homography at another scale
    EXPECT_TRUE(r.flags & TWO_PLANE_SAME_PLANE);
    r = tp->evaluate(H, Matx33d(1, 2, 3, 2, 4, 6, 0, 0, 1));
    EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, r.decision);
    EXPECT_TRUE(r.flags & TWO_PLANE_SINGULAR);
    Matx33d bad = H;
    bad(1, 1) = std::numeric_limits<double>::quiet_NaN();
    r = tp->evaluate(H, bad);
    EXPECT_TRUE(r.flags & TWO_PLANE_NONFINITE);
    r = tp->evaluate(Matx33d::zeros(), H);
    EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, r.decision);
    EXPECT_THROW(tp->evaluate(H, H, std::vector<Point2f>(3), std::vector<Point2f>(4)), cv::Exception);
    TwoPlaneResult withF;
    withF.F = Matx33d(0, -1, 0, 1, 0, 0, 0, 0, 0);
    EXPECT_THROW(tp->computePose(withF, Matx33d::zeros(), Matx33d::eye(), std::vector<Point2f>(10),
                                 std::vector<Point2f>(10)),
                 cv::Exception);
}

TEST(Recog3D_TwoPlaneEpipolarConsistency, pose_from_exact_geometry)
{
    RNG rng(8);
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    // 40 points, and 1200, of which computePose() lets an even sample pick E's decomposition
    // (those geometries drawn until 20 have a usable eigen gap).
    int large = 0;
    for (int trial = 0; trial < 20 || (large < 20 && trial < 100); trial++)
    {
        const TwoPlaneGeometry g = randomGeometry(rng, trial < 20 ? 20 : 600);
        TwoPlaneResult r = tp->evaluate(g.H1, g.H2, g.p1, g.p2);
        if (trial >= 20 && r.flags == TWO_PLANE_SMALL_EIGEN_GAP)
            continue;
        large += trial >= 20;
        ASSERT_EQ(TWO_PLANE_CONSISTENT, r.decision) << "trial " << trial << " flags " << r.flags;
        ASSERT_TRUE(tp->computePose(r, g.K, g.K, g.p1, g.p2));
        Vec3d rvec;
        Rodrigues(Mat(r.R * g.R.t()), rvec);
        EXPECT_LT(cv::norm(rvec) * 180. / CV_PI, 1e-6);
        EXPECT_LT(cv::norm(r.t - g.t * (1. / cv::norm(g.t))), 1e-6);
        const double tn = cv::norm(g.t);
        EXPECT_LT(cv::norm(r.normal1 - g.n1), 1e-6);
        EXPECT_LT(cv::norm(r.normal2 - g.n2), 1e-6);
        EXPECT_NEAR(tn / g.d1, r.inverseDistance1, 1e-6);
        EXPECT_NEAR(tn / g.d2, r.inverseDistance2, 1e-6);
    }
    EXPECT_EQ(20, large);
}

}} // namespace

namespace opencv_test { namespace {

using namespace recog3d_test;

double rotationErrorDeg(const Matx33d& A, const Matx33d& B)
{
    Vec3d rvec;
    Rodrigues(Mat(A * B.t()), rvec);
    return cv::norm(rvec) * 180. / CV_PI;
}

double directionErrorDeg(const Vec3d& a, const Vec3d& b)
{
    const double c = a.dot(b) / (cv::norm(a) * cv::norm(b));
    return std::acos(std::max(-1., std::min(1., c))) * 180. / CV_PI;
}

std::vector<int> availableRefinements()
{
    std::vector<int> out;
    for (int m : { POSE_REFINE_CERES, POSE_REFINE_OPENGV })
        if (TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(m))
            out.push_back(m);
    return out;
}

TEST(Recog3D_TwoPlaneEpipolarConsistency, pose_refinement_settings)
{
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    EXPECT_TRUE(TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(POSE_REFINE_NONE));
    EXPECT_FALSE(TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(7));
    EXPECT_EQ(POSE_REFINE_NONE, tp->getPoseRefinement());
    EXPECT_THROW(tp->setPoseRefinement(7), cv::Exception);
    for (int m : { POSE_REFINE_CERES, POSE_REFINE_OPENGV })
    {
        if (!TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(m))
        {
            EXPECT_THROW(tp->setPoseRefinement(m), cv::Exception);
            continue;
        }
        tp->setPoseRefinement(m);
        EXPECT_EQ(m, throughFileStorage(tp, TwoPlaneEpipolarConsistency::create())->getPoseRefinement());
        tp->setMaxRelativeError(0.125);
        EXPECT_EQ(0.125, throughFileStorage(tp, TwoPlaneEpipolarConsistency::create())->getMaxRelativeError());
        EXPECT_THROW(tp->setMaxRelativeError(0.), cv::Exception);
    }
}

// The closed form takes the pose from F of two fitted homographies; the backends
// refine it on the points of both planes. With 0.5 px noise they must lower the
// translation error by half without a worse rotation, and keep an exact pose exact.
TEST(Recog3D_TwoPlaneEpipolarConsistency, pose_refinement_lowers_the_error_under_noise)
{
    const std::vector<int> backends = availableRefinements();
    if (backends.empty())
        RECOG3D_SKIP_UNLESS_REQUIRED("built without Ceres and OpenGV");
    for (int backend : backends)
    {
        RNG rng(2024), noise = noiseGenerator(2024);
        Ptr<TwoPlaneEpipolarConsistency> closed = TwoPlaneEpipolarConsistency::create();
        Ptr<TwoPlaneEpipolarConsistency> refined = TwoPlaneEpipolarConsistency::create();
        refined->setPoseRefinement(backend);
        double rot[2] = { 0, 0 }, dir[2] = { 0, 0 };
        int runs = 0;
        for (int trial = 0; trial < 30; trial++)
        {
            const TwoPlaneGeometry g = randomGeometry(rng);
            {
                TwoPlaneResult exact = refined->evaluate(g.H1, g.H2, g.p1, g.p2);
                if (exact.decision != TWO_PLANE_CONSISTENT)
                    continue;  // an ill-conditioned pair: no F to refine
                ASSERT_TRUE(refined->computePose(exact, g.K, g.K, g.p1, g.p2));
                EXPECT_LT(rotationErrorDeg(exact.R, g.R), 1e-5) << "backend " << backend;
                EXPECT_LT(directionErrorDeg(exact.t, g.t), 1e-5) << "backend " << backend;
            }
            std::vector<Point2d> q2(g.p2);
            std::vector<Point2f> a[2], b[2];
            for (size_t i = 0; i < q2.size(); i++)
            {
                q2[i] += Point2d(noise.gaussian(0.5), noise.gaussian(0.5));
                const int k = i < q2.size() / 2 ? 0 : 1;
                a[k].push_back(Point2f(g.p1[i]));
                b[k].push_back(Point2f(q2[i]));
            }
            const Matx33d H1(findHomography(a[0], b[0], 0)), H2(findHomography(a[1], b[1], 0));
            TwoPlaneResult r0 = closed->evaluate(H1, H2, g.p1, q2);
            if (r0.decision != TWO_PLANE_CONSISTENT)
                continue;
            TwoPlaneResult r1 = r0;
            ASSERT_TRUE(closed->computePose(r0, g.K, g.K, g.p1, q2));
            ASSERT_TRUE(refined->computePose(r1, g.K, g.K, g.p1, q2));
            rot[0] += rotationErrorDeg(r0.R, g.R);
            rot[1] += rotationErrorDeg(r1.R, g.R);
            dir[0] += directionErrorDeg(r0.t, g.t);
            dir[1] += directionErrorDeg(r1.t, g.t);
            runs++;
        }
        ASSERT_GE(runs, 20);
        std::cout << "backend " << backend << " over " << runs << " noisy pairs: mean rotation error "
                  << rot[0] / runs << " -> " << rot[1] / runs << " deg, translation direction " << dir[0] / runs
                  << " -> " << dir[1] / runs << " deg" << std::endl;
        // Measured: translation 1.45 -> 0.20 (Ceres) / 0.24 deg (OpenGV); the rotation is
        // already close to the noise floor: 0.192 -> 0.128 / 0.134 deg.
        EXPECT_LT(dir[1], 0.5 * dir[0]) << "backend " << backend;
        EXPECT_LT(rot[1], 1.2 * rot[0]) << "backend " << backend;
    }
}

}} // namespace

namespace opencv_test { namespace {

using namespace recog3d_test;

// The three parts of the class, each called on its own.

// The check: on exact geometry it recovers F with zero Eq. 7 error; its thresholds are
// the ones it is given; it gives what the public evaluate() gives.
TEST(Recog3D_TwoPlaneParts, check_alone)
{
    RNG rng(31);
    const recog3d::TwoPlaneThresholds loose{ 0.03, 0.3, 1e-6 }, strict{ 1e-12, 0.3, 1e-6 };
    Ptr<TwoPlaneEpipolarConsistency> tp = TwoPlaneEpipolarConsistency::create();
    tp->setMinEigenGap(1e-6);
    for (int trial = 0; trial < 10; trial++)
    {
        const TwoPlaneGeometry g = randomGeometry(rng);
        const TwoPlaneResult r = recog3d::checkTwoPlanes(g.H1, g.H2, g.p1, g.p2, loose);
        ASSERT_EQ(TWO_PLANE_CONSISTENT, r.decision) << "trial " << trial << " flags " << r.flags;
        EXPECT_LT(distanceUpToScale(r.F, g.F), 1e-8);
        EXPECT_LT(r.consistencyError, 1e-9);
        const TwoPlaneResult pub = tp->evaluate(g.H1, g.H2, g.p1, g.p2);
        EXPECT_EQ(0., cv::norm(pub.F, r.F, NORM_INF));
        EXPECT_EQ(pub.consistencyError, r.consistencyError);
        // A threshold below the rounding of exact geometry rejects the same pair.
        const TwoPlaneResult tight = recog3d::checkTwoPlanes(g.H1, g.H2, g.p1, g.p2, strict);
        EXPECT_EQ(r.consistencyError <= 1e-12 ? TWO_PLANE_CONSISTENT : TWO_PLANE_INCONSISTENT, tight.decision);
    }
    // Two homographies of different motions: inconsistent.
    const TwoPlaneGeometry a = randomGeometry(rng), b = randomGeometry(rng);
    EXPECT_EQ(TWO_PLANE_INCONSISTENT, recog3d::checkTwoPlanes(a.H1, b.H2, a.p1, b.p2, loose).decision);
}

// The search: on a box corner it finds the second face from a candidate seed or from the
// robust seed; with neither it verifies nothing.
TEST(Recog3D_TwoPlaneParts, search_alone)
{
    const TwoPlaneScene s = makeBoxCornerScene(800, 60, 91);
    std::vector<int> planeA, planeB;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (s.isInlier[i])
            (s.train[s.matches[i].trainIdx].pt.x < 320.f ? planeA : planeB).push_back((int)i);
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    const Verification first = ver->verify(s.query, s.train, s.matches, planeA, s.H, s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, first.decision);
    const recog3d::TwoPlaneThresholds thresholds{ 0.03, 0.3, 0.02 };
    const TwoPlaneResult fromBin = recog3d::searchSecondPlane(s.query, s.train, s.matches, first, { planeB }, *ver,
                                                              s.trainSize, s.querySize,
                                                              recog3d::SecondPlaneSearch{ 10, 4., false }, thresholds);
    EXPECT_EQ(TWO_PLANE_CONSISTENT, fromBin.decision);
    EXPECT_EQ(1, fromBin.secondSeeds);
    const TwoPlaneResult robust = recog3d::searchSecondPlane(s.query, s.train, s.matches, first, {}, *ver,
                                                             s.trainSize, s.querySize,
                                                             recog3d::SecondPlaneSearch{ 10, 4., true }, thresholds);
    EXPECT_EQ(TWO_PLANE_CONSISTENT, robust.decision);
    const TwoPlaneResult none = recog3d::searchSecondPlane(s.query, s.train, s.matches, first, { planeB }, *ver,
                                                           s.trainSize, s.querySize,
                                                           recog3d::SecondPlaneSearch{ 0, 4., false }, thresholds);
    EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, none.decision);
    EXPECT_EQ(TWO_PLANE_NO_SECOND, none.flags);
    EXPECT_EQ(0, none.secondSeeds);
}

// The pose: from the F of exact geometry it recovers R, t and the planes; a zero F gives none.
TEST(Recog3D_TwoPlaneParts, pose_alone)
{
    RNG rng(32);
    const TwoPlaneGeometry g = randomGeometry(rng);
    TwoPlaneResult r = recog3d::checkTwoPlanes(g.H1, g.H2, g.p1, g.p2, recog3d::TwoPlaneThresholds{ 0.03, 0.3, 1e-6 });
    ASSERT_EQ(TWO_PLANE_CONSISTENT, r.decision);
    ASSERT_TRUE(recog3d::computeRelativePose(r, g.K, g.K, g.p1, g.p2, POSE_REFINE_NONE));
    EXPECT_LT(rotationErrorDeg(r.R, g.R), 1e-6);
    EXPECT_LT(directionErrorDeg(r.t, g.t), 1e-6);
    EXPECT_LT(cv::norm(r.normal1 - g.n1), 1e-6);
    EXPECT_NEAR(cv::norm(g.t) / g.d2, r.inverseDistance2, 1e-6);
    TwoPlaneResult zero;
    EXPECT_FALSE(recog3d::computeRelativePose(zero, g.K, g.K, g.p1, g.p2, POSE_REFINE_NONE));
    EXPECT_FALSE(zero.hasPose);
}

}} // namespace
