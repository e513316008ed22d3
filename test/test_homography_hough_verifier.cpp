// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"
#include "../src/damped_cost.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

TEST(Recog3D_HomographyHoughVerifier, damping_function_and_derivative)
{
    EXPECT_DOUBLE_EQ(0., recog3d::damp(0.));
    EXPECT_NEAR(std::log(2.), recog3d::damp(1.), 1e-15);
    EXPECT_NEAR(-std::log(11.), recog3d::damp(-10.), 1e-15);
    for (double e : { -7.3, -1.0, -0.2, 0.3, 1.0, 4.5, 120. })
    {
        const double h = 1e-6;
        const double fd = (recog3d::damp(e + h) - recog3d::damp(e - h)) / (2 * h);
        EXPECT_NEAR(fd, recog3d::dampDerivative(e), 1e-8) << e;
        EXPECT_EQ(e > 0, recog3d::damp(e) > 0);
        EXPECT_LT(std::abs(recog3d::damp(e)), std::abs(e) + 1e-12);  // damped: never larger than e
    }
}

//! Homography parameters near the identity: each entry off by up to `spread`, the projective ones by a fifth of that.
recog3d::HomographyParams randomParams(RNG& rng, double spread)
{
    recog3d::HomographyParams h;
    for (int i = 0; i < 8; i++)
        h[i] = (i == 0 || i == 4 ? 1. : 0.) + rng.uniform(-spread, spread);
    h[6] *= 0.2;
    h[7] *= 0.2;
    return h;
}

TEST(Recog3D_HomographyHoughVerifier, damped_residual_jacobian_matches_finite_differences)
{
    RNG rng(7);
    for (int trial = 0; trial < 50; trial++)
    {
        const recog3d::HomographyParams h = randomParams(rng, 0.2);
        const Point2d p1(rng.uniform(-1., 1.), rng.uniform(-1., 1.)), p2(rng.uniform(-1., 1.), rng.uniform(-1., 1.));
        const double pxPerUnit = 150., sigma = 1.5;
        Vec2d r;
        Matx<double, 2, 8> J;
        ASSERT_TRUE(recog3d::dampedResidual(h, p1, p2, pxPerUnit, sigma, r, &J));
        for (int k = 0; k < 8; k++)
        {
            const double step = 1e-7;
            recog3d::HomographyParams hp = h, hm = h;
            hp[k] += step;
            hm[k] -= step;
            Vec2d rp, rm;
            recog3d::dampedResidual(hp, p1, p2, pxPerUnit, sigma, rp, 0);
            recog3d::dampedResidual(hm, p1, p2, pxPerUnit, sigma, rm, 0);
            for (int c = 0; c < 2; c++)
                EXPECT_NEAR((rp[c] - rm[c]) / (2 * step), J(c, k), 1e-4 * (1 + std::abs(J(c, k))))
                    << "trial " << trial << " param " << k;
        }
    }
}

//! `n` random point pairs in the square of Hartley-normalised coordinates.
void randomNormalisedPairs(RNG& rng, int n, std::vector<Point2d>& p1, std::vector<Point2d>& p2)
{
    p1.resize(n);
    p2.resize(n);
    for (int i = 0; i < n; i++)
    {
        p1[i] = Point2d(rng.uniform(-1.4, 1.4), rng.uniform(-1.4, 1.4));
        p2[i] = Point2d(rng.uniform(-1.4, 1.4), rng.uniform(-1.4, 1.4));
    }
}

//! n normalised points of H, 0.7 px noise (at pxPerUnit), every 10th a gross outlier.
void noisyPlanePairs(RNG& rng, const Matx33d& H, int n, double pxPerUnit, std::vector<Point2d>& p1,
                     std::vector<Point2d>& p2)
{
    p1.clear();
    p2.clear();
    RNG noise = noiseGenerator(rng.next());
    for (int i = 0; i < n; i++)
    {
        const Point2d a(rng.uniform(-1.3, 1.3), rng.uniform(-1.3, 1.3));
        Point2d b;
        ASSERT_TRUE(recog3d::project(H, a, b));
        if (i % 10 == 0)
            b += Point2d(rng.uniform(-0.3, 0.3), rng.uniform(-0.3, 0.3));
        else
            b += Point2d(noise.gaussian(0.7), noise.gaussian(0.7)) * (1. / pxPerUnit);
        p1.push_back(a);
        p2.push_back(b);
    }
}

// An affine-only step solves the 6 x 6 block; the 8 x 8 system with unit rows for the
// fixed projective unknowns (what the fit solved before) must give the same bits.
TEST(Recog3D_HomographyHoughVerifier, affine_step_equals_the_full_system_with_unit_rows)
{
    RNG rng(12);
    std::vector<Point2d> p1, p2;
    randomNormalisedPairs(rng, 25, p1, p2);
    for (int trial = 0; trial < 50; trial++)
    {
        const recog3d::HomographyParams h = randomParams(rng, 0.3);
        Matx<double, 8, 8> JtJ;
        recog3d::HomographyParams Jtr;
        recog3d::dampedNormalEquations(h, p1.data(), p2.data(), (int)p1.size(), 180., 1.5, 6, JtJ, Jtr);
        for (int a = 0; a < 6; a++)
            for (int b = 0; b < a; b++)
                JtJ(a, b) = JtJ(b, a);
        const double lambda = std::pow(10., rng.uniform(-8., 3.));
        Matx<double, 8, 8> A = JtJ;
        recog3d::HomographyParams rhs = -Jtr, full, block;
        for (int a = 0; a < 8; a++)
        {
            if (a < 6)
                A(a, a) += lambda * std::max(JtJ(a, a), 1e-12);
            else
            {
                A(a, a) = 1.;
                rhs[a] = 0.;
            }
        }
        ASSERT_TRUE(recog3d::choleskySolve(A, rhs, full));
        ASSERT_TRUE(recog3d::dampedStep<6>(JtJ, Jtr, lambda, block));
        EXPECT_EQ(0, std::memcmp(full.val, block.val, sizeof(full.val))) << "trial " << trial << ": " << full << " vs " << block;
    }
}

// The inliers of a re-collection keep one match per query keypoint: the lowest index,
// ascending, whatever the order and repetitions of the input.
TEST(Recog3D_HomographyHoughVerifier, one_match_per_query_keypoint_keeps_the_lowest_index)
{
    RNG rng(13);
    for (int trial = 0; trial < 200; trial++)
    {
        std::vector<DMatch> matches(rng.uniform(1, 300));
        const int nQuery = rng.uniform(1, 400);
        for (DMatch& m : matches)
            m = DMatch(rng.uniform(0, nQuery), 0, 0.f);
        std::vector<int> idx;
        for (int i = 0; i < (int)matches.size(); i++)
            if (rng.uniform(0., 1.) < 0.6)
                idx.push_back(i);
        if (trial % 2)  // shuffled, with repeats
        {
            for (int k = 0; k < 5 && !idx.empty(); k++)
                idx.push_back(idx[rng.uniform(0, (int)idx.size())]);
            for (int k = (int)idx.size() - 1; k > 0; k--)
                std::swap(idx[k], idx[rng.uniform(0, k + 1)]);
        }
        std::map<int, int> lowest;  // query keypoint -> lowest index
        for (int i : idx)
            if (!lowest.count(matches[i].queryIdx) || i < lowest[matches[i].queryIdx])
                lowest[matches[i].queryIdx] = i;
        std::vector<int> expect;
        for (const auto& q : lowest)
            expect.push_back(q.second);
        std::sort(expect.begin(), expect.end());
        recog3d::keepOnePerQuery(matches, idx);
        EXPECT_EQ(expect, idx) << "trial " << trial;
    }
}

// The later rounds of a refinement fit an almost equal set, starting at the previous
// round's minimum. Warm-started with the damping the previous fit ended with, such a
// fit needs few steps; started cold it takes the heavily damped steps again. Both must
// reach the same minimum, to within the convergence tolerance.
TEST(Recog3D_HomographyHoughVerifier, warm_started_fit_reaches_the_same_minimum_in_fewer_steps)
{
    RNG rng(5);
    const double pxPerUnit = 200., sigma = 1.5;
    const Matx33d H(1.1, 0.2, 0.05, -0.1, 0.9, -0.1, 0.15, -0.2, 1.);
    std::vector<Point2d> p1, p2;
    noisyPlanePairs(rng, H, 300, pxPerUnit, p1, p2);
    // Round 1: the first 200 points, from the similarity part of H, as a Hough seed.
    recog3d::HomographyParams h(1., 0.2, 0.05, -0.2, 1., -0.1, 0., 0.);
    double damping = -1;
    int first = 0;
    recog3d::minimiseDampedCost(h, p1.data(), p2.data(), 200, pxPerUnit, sigma, 50, false, &first, &damping);
    ASSERT_GT(damping, 0);
    recog3d::HomographyParams truth;
    ASSERT_TRUE(recog3d::matrixToParams(H, truth));
    EXPECT_LT(recog3d::maxShift(h, truth, pxPerUnit), 1.);  // pixels, at the corners of the point square

    // Round 2: all 300 points, warm and cold.
    recog3d::HomographyParams warm = h, cold = h;
    int warmSteps = 0, coldSteps = 0;
    recog3d::minimiseDampedCost(warm, p1.data(), p2.data(), 300, pxPerUnit, sigma, 50, false, &warmSteps, &damping);
    recog3d::minimiseDampedCost(cold, p1.data(), p2.data(), 300, pxPerUnit, sigma, 50, false, &coldSteps);
    std::cout << "round 1: " << first << " steps; round 2 warm: " << warmSteps << ", cold: " << coldSteps
              << std::endl;
    EXPECT_GE(first, 8);
    EXPECT_LE(2 * warmSteps, coldSteps);
    EXPECT_LT(recog3d::maxShift(warm, cold, pxPerUnit), 2 * recog3d::kConvergedShiftPx);
    EXPECT_LT(recog3d::maxShift(warm, truth, pxPerUnit), 1.);
}

// A fit on matches no homography explains is given up once it is near Gauss-Newton and
// still holds fewer than minPoints points within the radius; a fit on a plane never is.
TEST(Recog3D_HomographyHoughVerifier, fit_on_chance_matches_is_abandoned_fit_on_a_plane_is_not)
{
    RNG rng(9);
    const double pxPerUnit = 200., sigma = 1.5;
    recog3d::FitAbandon abandon;
    abandon.minPoints = 6;
    abandon.radiusPx = 3.;
    abandon.afterSteps = 10;

    // The plane: 300 noisy points of H, from a similarity seed.
    const Matx33d H(1.1, 0.2, 0.05, -0.1, 0.9, -0.1, 0.15, -0.2, 1.);
    std::vector<Point2d> p1, p2;
    noisyPlanePairs(rng, H, 300, pxPerUnit, p1, p2);
    const recog3d::HomographyParams seed(1., 0.2, 0.05, -0.2, 1., -0.1, 0., 0.);
    recog3d::HomographyParams free = seed, kept = seed;
    int freeSteps = 0, keptSteps = 0;
    recog3d::minimiseDampedCost(free, p1.data(), p2.data(), 300, pxPerUnit, sigma, 50, false, &freeSteps);
    recog3d::minimiseDampedCost(kept, p1.data(), p2.data(), 300, pxPerUnit, sigma, 50, false, &keptSteps, 0, abandon);
    EXPECT_GT(freeSteps, abandon.afterSteps);  // the check ran
    EXPECT_EQ(freeSteps, keptSteps);
    EXPECT_EQ(0, std::memcmp(free.val, kept.val, sizeof(free.val)));

    // Chance matches: no homography puts 6 of 30 random pairs within 3 px.
    randomNormalisedPairs(rng, 30, p1, p2);
    recog3d::HomographyParams chanceFree = recog3d::HomographyParams(1., 0., 0., 0., 1., 0., 0., 0.);
    recog3d::HomographyParams chanceKept = chanceFree;
    recog3d::minimiseDampedCost(chanceFree, p1.data(), p2.data(), 30, pxPerUnit, sigma, 50, false, &freeSteps);
    recog3d::minimiseDampedCost(chanceKept, p1.data(), p2.data(), 30, pxPerUnit, sigma, 50, false, &keptSteps, 0,
                                abandon);
    std::cout << "chance matches: " << freeSteps << " steps, abandoned after " << keptSteps << std::endl;
    EXPECT_GT(freeSteps, keptSteps);
    EXPECT_GE(keptSteps, abandon.afterSteps);
    EXPECT_FALSE(recog3d::enoughWithin(chanceKept, p1.data(), p2.data(), 30, pxPerUnit, abandon.radiusPx,
                                       abandon.minPoints));

    // enoughWithin against a direct count, for radii that hold none, some and all points.
    const recog3d::HomographyParams h = randomParams(rng, 0.3);
    for (double radiusPx : { 1.5, 150., 300., 600., 1.5e6 })
    {
        const double limit = radiusPx / pxPerUnit;
        int count = 0;
        for (int i = 0; i < 30; i++)
        {
            double u, v, iw;
            count += recog3d::mapPoint(h, p1[i], u, v, iw) && std::abs(p2[i].x - u) <= limit &&
                     std::abs(p2[i].y - v) <= limit;
        }
        for (int enough : { 1, count, count + 1 })
            EXPECT_EQ(count >= enough,
                      recog3d::enoughWithin(h, p1.data(), p2.data(), 30, pxPerUnit, radiusPx, enough))
                << "radius " << radiusPx << " px, enough " << enough;
    }
}

struct PerspectiveCase
{
    double degrees;
    double outlierRatio;
};

class Recog3D_HomographyHoughVerifier_Perspective : public ::testing::TestWithParam<PerspectiveCase>
{
};

// Strong out-of-plane rotation, 1 px noise, outliers in the pool; seeded from the
// top Hough cluster exactly as the recognizer does.
TEST_P(Recog3D_HomographyHoughVerifier_Perspective, recovers_true_homography)
{
    const PerspectiveCase pc = GetParam();
    int totalIterations = 0, paperIterations = 0, runs = 0;
    for (uint64 seed = 1; seed <= 5; seed++)
    {
        const Matx33d H = orbitPlaneHomography(pc.degrees);
        const int nIn = 150;
        const int nOut = (int)std::lround(nIn * pc.outlierRatio / (1 - pc.outlierRatio));
        const PlaneScene s = makePlaneScene(H, nIn, nOut, seed * 100 + (uint64)pc.degrees);
        std::vector<HoughCluster> clusters;
        SimilarityHough::create()->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
        ASSERT_FALSE(clusters.empty());
        Ptr<HomographyHoughVerifier> verifier = HomographyHoughVerifier::create();
        const Verification v = verifier->verify(s.query, s.train, s.matches, clusters[0].matches, Matx33d::zeros(),
                                                s.trainSize, s.querySize);
        // The paper's loop alone, without the restarts from the support halves.
        verifier->setRestartSupport(0);
        const Verification single = verifier->verify(s.query, s.train, s.matches, clusters[0].matches,
                                                     Matx33d::zeros(), s.trainSize, s.querySize);
        EXPECT_EQ(v.inliers, single.inliers) << "seed " << seed << ": a restart changed a clean solution";
        paperIterations += single.iterations;
        ASSERT_NE(VERIFY_REJECT, v.decision) << "seed " << seed;
        int tp = 0;
        for (int i : v.inliers)
            tp += s.isInlier[i];
        const double precision = (double)tp / v.numInliers, recall = (double)tp / nIn;
        // Error over the part of the view that lands in the query: the grid error is
        // dominated by the far, foreshortened side that no keypoint constrains.
        EXPECT_LT(meanTransferError(v.transform, H, Size(640, 480)), 1.0) << "seed " << seed;
        EXPECT_GE(precision, 0.98) << "seed " << seed;
        EXPECT_GE(recall, 0.9) << "seed " << seed;
        totalIterations += v.iterations;
        runs++;
    }
    std::cout << "rounds per case: " << (double)paperIterations / runs << " without restarts, "
              << (double)totalIterations / runs << " with" << std::endl;
    EXPECT_LE((double)paperIterations / runs, 3.0);
    // Each restart from half the support needs one or two rounds to show it is in the
    // same basin (measured over these cases: 4.6-5.0 rounds in all, 2.4-2.6 without).
    EXPECT_LE((double)totalIterations / runs, 8.5);
}

INSTANTIATE_TEST_CASE_P(Recog3D, Recog3D_HomographyHoughVerifier_Perspective,
                        ::testing::Values(PerspectiveCase{ 50, 0.5 }, PerspectiveCase{ 50, 0.9 },
                                          PerspectiveCase{ 60, 0.7 }, PerspectiveCase{ 70, 0.5 },
                                          PerspectiveCase{ 70, 0.9 }));

// Why the default seed is the least-squares similarity of the cluster, not the bin
// centre S_b: over 0-70 degrees of slant (steps of 10) and 50/70/90% outliers, 10 seeds
// each (240 scenes, 150 inliers, measured with 20 fit steps) both succeed in 240, mean
// error 0.270 px each, and the LS seed needs slightly fewer rounds (4.64 vs 4.70). With
// 10 fit steps the gap is larger: 240 vs 239, 0.273 vs 0.281 px, 4.58 vs 6.08 rounds.
// The LS seed also needs no Hough bin. This subset keeps the comparison honest in CI
// (measured: 40 of 40 each, error sums 9.372 px each, 199 rounds each).
TEST(Recog3D_HomographyHoughVerifier, least_squares_seed_beats_bin_centre)
{
    const Size size(640, 480);
    int success[2] = { 0, 0 }, rounds[2] = { 0, 0 };
    double error[2] = { 0, 0 };
    for (double degrees : { 0., 40., 60., 70. })
        for (double outliers : { 0.5, 0.9 })
            for (uint64 seed = 1; seed <= 5; seed++)
            {
                const Matx33d H = orbitPlaneHomography(degrees);
                const int nOut = (int)std::lround(150 * outliers / (1 - outliers));
                const PlaneScene s = makePlaneScene(H, 150, nOut, seed * 1000 + (uint64)degrees);
                std::vector<HoughCluster> clusters;
                SimilarityHough::create()->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
                ASSERT_FALSE(clusters.empty());
                for (int mode = 0; mode < 2; mode++)
                {
                    const Verification v = HomographyHoughVerifier::create()->verify(
                        s.query, s.train, s.matches, clusters[0].matches,
                        mode == 0 ? Matx33d::zeros() : clusters[0].similarity, s.trainSize, s.querySize);
                    if (v.decision == VERIFY_REJECT)
                        continue;
                    const double e = meanTransferError(v.transform, H, size);
                    success[mode] += e < 2.;
                    error[mode] += std::min(e, 100.);
                    rounds[mode] += v.iterations;
                }
            }
    std::cout << "LS seed: " << success[0] << "/40 within 2 px, error sum " << error[0] << ", rounds " << rounds[0]
              << "; bin centre: " << success[1] << "/40, " << error[1] << ", " << rounds[1] << std::endl;
    // Measured 40 of 40 each: a verifier that rejected, or missed, most cases fails here
    // whatever the bin centre does.
    EXPECT_GE(success[0], 38);
    EXPECT_GE(success[0], success[1]);
    // Both seeds usually reach the same minimum; each fit stops once its steps move the
    // model by less than recog3d::kConvergedShiftPx, so two fits of one minimum differ by
    // up to that much per case.
    EXPECT_LE(error[0], error[1] + 40 * recog3d::kConvergedShiftPx);
    EXPECT_LE(rounds[0], rounds[1]);
}

// A fit to one part of a plane extrapolates badly elsewhere (the homogr pairs
// BostonLib and WhiteBoard split into partial detections this way). Started from
// such a fit on the whole support, the damped fit must reach the full plane within
// the default number of Levenberg-Marquardt steps.
TEST(Recog3D_HomographyHoughVerifier, fit_from_a_partial_plane_reaches_the_whole_plane)
{
    const Size size(640, 480);
    const Matx33d H = orbitPlaneHomography(65.);
    const PlaneScene s = makePlaneScene(H, 300, 100, 77, 1.5);
    std::vector<Point2f> part1, part2;
    std::vector<int> support;
    for (size_t i = 0; i < s.matches.size(); i++)
    {
        if (!s.isInlier[i])
            continue;
        support.push_back((int)i);
        const Point2f p1 = s.train[s.matches[i].trainIdx].pt;
        if (p1.x < size.width / 5 && p1.y < size.height / 2)
        {
            part1.push_back(p1);
            part2.push_back(s.query[s.matches[i].queryIdx].pt);
        }
    }
    ASSERT_GE(part1.size(), 12u);
    const Matx33d partial(findHomography(part1, part2, 0));
    int startInliers = 0;
    for (int i : support)
    {
        const Vec3d q = partial * Vec3d(s.train[s.matches[i].trainIdx].pt.x, s.train[s.matches[i].trainIdx].pt.y, 1.);
        const Point2d d = Point2d(q[0] / q[2], q[1] / q[2]) - Point2d(s.query[s.matches[i].queryIdx].pt);
        startInliers += d.dot(d) <= 9.;
    }
    ASSERT_LT(startInliers, 200) << "the start must explain only part of the plane at 3 px";
    const double startError = meanTransferError(partial, H, size);

    Ptr<HomographyHoughVerifier> verifier = HomographyHoughVerifier::create();
    verifier->setRestartSupport(0);
    const Verification v = verifier->verify(s.query, s.train, s.matches, support, partial, s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, v.decision);
    int tp = 0;
    for (int i : v.inliers)
        tp += s.isInlier[i];
    std::cout << "start: " << startInliers << "/300 within 3 px, error " << startError << " px -> " << meanTransferError(v.transform, H, size) << " px, "
              << tp << "/300 inliers recovered" << std::endl;
    EXPECT_LT(meanTransferError(v.transform, H, size), 1.0);
    // 1.5 px noise per axis leaves 1 - exp(-2) = 86% of the true matches within 3 px.
    EXPECT_GE(tp, 240);
}

// A broad Hough bin can hold both faces of a box corner. The fit to the mixture bends to
// neither and collapses to a small support; the restarts from the halves of the collapsed
// seed must then recover one face whole.
TEST(Recog3D_HomographyHoughVerifier, seed_mixing_two_planes_recovers_one)
{
    const TwoPlaneScene s = makeBoxCornerScene(100, 90, 77);
    std::vector<int> seed;
    int onA = 0, onB = 0;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (s.isInlier[i])
        {
            seed.push_back((int)i);
            (s.train[s.matches[i].trainIdx].pt.x < 320 ? onA : onB)++;
        }
    ASSERT_GE(onA, 40);
    ASSERT_GE(onB, 40);
    Ptr<HomographyHoughVerifier> verifier = HomographyHoughVerifier::create();
    int recovered[2] = { 0, 0 };
    for (int restarts : { 0, 1 })
    {
        verifier->setRestartSupport(restarts ? 40 : 0);
        const Verification v = verifier->verify(s.query, s.train, s.matches, seed, Matx33d::zeros(), s.trainSize,
                                                s.querySize);
        if (restarts)
        {
            ASSERT_NE(VERIFY_REJECT, v.decision);
        }
        int a = 0, b = 0, wrong = 0;
        for (int i : v.inliers)
        {
            if (!s.isInlier[i])
                wrong++;
            else
                (s.train[s.matches[i].trainIdx].pt.x < 320 ? a : b)++;
        }
        std::cout << "two-plane seed (" << onA << " + " << onB << "), restarts " << restarts << ": decision "
                  << v.decision << ", inliers " << a << " on A, " << b << " on B, " << wrong << " outliers" << std::endl;
        recovered[restarts] = std::max(a, b);
        if (restarts)
        {
            // One face, whole and alone.
            EXPECT_GE(std::max(a, b), 0.9 * (a >= b ? onA : onB));
            EXPECT_LE(std::min(a, b) + wrong, 1);
        }
    }
    // Without the restarts the fit to the mixture keeps less than half of a face (measured:
    // 14 of 45, and 2 of the other face).
    EXPECT_LT(recovered[0], recovered[1] / 2);
}

// A large support: the first round fits a sample of the seed, the later rounds all
// the matches collected; the final H has the precision of thousands of matches.
TEST(Recog3D_HomographyHoughVerifier, large_support_final_fit_uses_every_inlier)
{
    const Matx33d H = orbitPlaneHomography(40.);
    const PlaneScene s = makePlaneScene(H, 3000, 1000, 4242);
    std::vector<HoughCluster> clusters;
    SimilarityHough::create()->cluster(s.query, s.matches, { s.train }, { s.trainSize }, clusters);
    ASSERT_FALSE(clusters.empty());
    const Verification v = HomographyHoughVerifier::create()->verify(s.query, s.train, s.matches, clusters[0].matches,
                                                                     Matx33d::zeros(), s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, v.decision);
    int tp = 0;
    for (int i : v.inliers)
        tp += s.isInlier[i];
    // Over the true inliers' training points: where the matches constrain H.
    double sum = 0;
    int n = 0;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (s.isInlier[i])
        {
            const Point2d p(s.train[s.matches[i].trainIdx].pt);
            sum += cv::norm(mapPoint(v.transform, p) - mapPoint(H, p));
            n++;
        }
    const double err = sum / n;
    std::cout << "seed " << clusters[0].matches.size() << " matches: " << v.numInliers << " inliers (" << tp
              << " true), mean transfer error " << err << " px, " << v.iterations << " rounds" << std::endl;
    EXPECT_GE(tp, 2900);
    EXPECT_LE(v.numInliers - tp, 10);
    EXPECT_LT(err, 0.1);
}

// A restart that wins with a large support is fitted again on all of it: the seed holds
// both faces of a box corner, a restart from one half finds one face, and the returned H
// has the precision of all that face's matches, not of the 256-match sample the
// restart's rounds fit (measured: 0.078 px, 0.166 px without the final fit).
TEST(Recog3D_HomographyHoughVerifier, winning_restart_is_fitted_on_its_whole_support)
{
    const TwoPlaneScene s = makeBoxCornerScene(3000, 90, 78);
    std::vector<int> seed;
    for (size_t i = 0; i < s.matches.size(); i++)
        if (s.isInlier[i])
            seed.push_back((int)i);
    const Verification v = HomographyHoughVerifier::create()->verify(s.query, s.train, s.matches, seed,
                                                                     Matx33d::zeros(), s.trainSize, s.querySize);
    ASSERT_NE(VERIFY_REJECT, v.decision);
    int count[2] = { 0, 0 }, wrong = 0;
    double error[2] = { 0, 0 };
    for (int i : v.inliers)
    {
        const Point2d p(s.train[s.matches[i].trainIdx].pt);
        const int face = p.x < 320 ? 0 : 1;  // plane B's H maps the right half in these coordinates
        if (!s.isInlier[i])
            wrong++;
        count[face]++;
        error[face] += cv::norm(mapPoint(v.transform, p) - mapPoint(face ? s.H2 : s.H, p));
    }
    const int face = count[1] > count[0] ? 1 : 0;
    const double meanError = error[face] / count[face];
    std::cout << "box corner seed of " << seed.size() << ": " << count[face] << " inliers on one face, "
              << count[1 - face] << " on the other, " << wrong << " wrong; mean error on its face " << meanError
              << " px, " << v.iterations << " rounds" << std::endl;
    EXPECT_GE(count[face], 1300);  // of 1350 per face
    EXPECT_LE(count[1 - face] + wrong, 10);  // at the seam both planes agree
    EXPECT_LT(meanError, 0.12);
}

TEST(Recog3D_HomographyHoughVerifier, numerically_stable_for_large_coordinates)
{
    // The same scene with every coordinate shifted by 1e6 px: the normalised fit must not care.
    const Matx33d H(1.1, 0.05, 20, -0.03, 0.95, 10, 1e-4, 2e-5, 1);
    PlaneScene s = makePlaneScene(H, 100, 50, 3);
    const Matx33d T(1, 0, 1e6, 0, 1, 1e6, 0, 0, 1);
    for (KeyPoint& k : s.train)
        k.pt += Point2f(1e6f, 1e6f);
    for (KeyPoint& k : s.query)
        k.pt += Point2f(1e6f, 1e6f);
    std::vector<int> seed;
    for (size_t i = 0; i < s.matches.size() && seed.size() < 12; i++)
        if (s.isInlier[i])
            seed.push_back((int)i);
    const Verification v =
        HomographyHoughVerifier::create(1.5, 3., 0.5, 30., 6, 0.3, 5, 10, 1e9)->verify(s.query, s.train, s.matches,
                                                                                        seed);
    ASSERT_NE(VERIFY_REJECT, v.decision);
    int tp = 0;
    for (int i : v.inliers)
        tp += s.isInlier[i];
    EXPECT_GE(tp, 90);
    EXPECT_LE(v.numInliers - tp, 2);
}

// A pool of fewer usable matches than minInliers can only be rejected: it is, without a fit
// (iterations 0). The same five matches, with minInliers 5, are fitted and accepted.
TEST(Recog3D_HomographyHoughVerifier, pool_below_min_inliers_is_rejected_without_a_fit)
{
    const Matx33d H(1.1, 0.05, 20, -0.03, 0.95, 10, 1e-4, 2e-5, 1);
    const PlaneScene s = makePlaneScene(H, 5, 0, 7);
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    ASSERT_EQ(6, ver->getMinInliers());
    const Verification few = ver->verify(s.query, s.train, s.matches, { 0, 1, 2, 3, 4 });
    EXPECT_EQ(VERIFY_REJECT, few.decision);
    EXPECT_EQ(0, few.iterations);
    EXPECT_TRUE(few.inliers.empty());
    ver->setMinInliers(5);
    ver->setMinVisible(0);
    const Verification enough = ver->verify(s.query, s.train, s.matches, { 0, 1, 2, 3, 4 });
    EXPECT_EQ(VERIFY_ACCEPT, enough.decision);
    EXPECT_GE(enough.iterations, 1);
    EXPECT_EQ(5, enough.numInliers);
}

TEST(Recog3D_HomographyHoughVerifier, bad_input_rejects_or_throws)
{
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    const Matx33d H = Matx33d::eye();
    // Fewer than four matches.
    PlaneScene s = makePlaneScene(H, 3, 0, 1);
    EXPECT_EQ(VERIFY_REJECT, ver->verify(s.query, s.train, s.matches, { 0, 1, 2 }).decision);
    // Collinear support.
    std::vector<KeyPoint> train, query;
    std::vector<DMatch> matches;
    std::vector<int> all;
    for (int i = 0; i < 30; i++)
    {
        train.push_back(KeyPoint(Point2f(10.f * i, 5.f * i), 8.f, 0.f));
        query.push_back(KeyPoint(Point2f(10.f * i + 3, 5.f * i + 1), 8.f, 0.f));
        matches.push_back(DMatch(i, i, 0, 0.f));
        all.push_back(i);
    }
    EXPECT_EQ(VERIFY_REJECT, ver->verify(query, train, matches, all).decision);
    // Coincident points.
    for (KeyPoint& k : train)
        k.pt = Point2f(7, 7);
    EXPECT_EQ(VERIFY_REJECT, ver->verify(query, train, matches, all).decision);
    // NaN/Inf coordinates and zero or negative scales: those matches are unusable.
    s = makePlaneScene(H, 40, 0, 2);
    std::vector<int> seed;
    for (int i = 0; i < 40; i++)
        seed.push_back(i);
    for (size_t i = 0; i < s.query.size(); i++)
    {
        if (i % 4 == 0)
            s.query[i].pt.x = std::numeric_limits<float>::quiet_NaN();
        else if (i % 4 == 1)
            s.train[i].pt.y = std::numeric_limits<float>::infinity();
        else if (i % 4 == 2)
            s.query[i].size = 0.f;
        else
            s.train[i].size = -2.f;
    }
    const Verification v = ver->verify(s.query, s.train, s.matches, seed);
    EXPECT_EQ(VERIFY_REJECT, v.decision);
    EXPECT_TRUE(v.inliers.empty());
    // A singular or non-finite seed transform, huge keypoint sizes: reject, never NaN.
    s = makePlaneScene(H, 40, 0, 3);
    EXPECT_EQ(VERIFY_REJECT, ver->verify(s.query, s.train, s.matches, seed, Matx33d(1, 1, 0, 1, 1, 0, 0, 0, 1)).decision);
    EXPECT_EQ(VERIFY_REJECT,
              ver->verify(s.query, s.train, s.matches, seed, Matx33d(1, 0, 0, 0, 1, 0, 0, 0, std::nan(""))).decision);
    for (KeyPoint& k : s.query)
        k.size = 1e30f;
    const Verification huge = ver->verify(s.query, s.train, s.matches, seed);
    EXPECT_EQ(VERIFY_REJECT, huge.decision);
    // Duplicated matches (the same pair listed twice) count once.
    s = makePlaneScene(H, 40, 0, 4);
    std::vector<DMatch> twice = s.matches;
    twice.insert(twice.end(), s.matches.begin(), s.matches.end());
    std::vector<int> seedOnce, seedTwice;
    for (int i = 0; i < (int)twice.size(); i++)
        (i < (int)s.matches.size() ? seedOnce : seedTwice).push_back(i);
    seedTwice.insert(seedTwice.begin(), seedOnce.begin(), seedOnce.end());
    const Verification once = ver->verify(s.query, s.train, s.matches, seedOnce);
    const Verification dup = ver->verify(s.query, s.train, twice, seedTwice);
    ASSERT_NE(VERIFY_REJECT, dup.decision);
    EXPECT_GE(once.numInliers, 38);  // 1 px noise: a match may fall outside 3 px
    EXPECT_EQ(once.numInliers, dup.numInliers);
    // Indices out of range throw.
    EXPECT_THROW(ver->verify(s.query, s.train, { DMatch(0, 999, 0, 0.f) }, { 0 }), cv::Exception);
    EXPECT_THROW(ver->verify(s.query, s.train, s.matches, { 12345 }), cv::Exception);
    EXPECT_THROW(HomographyHoughVerifier::create(-1.), cv::Exception);
    EXPECT_THROW(ver->setMinInliers(3), cv::Exception);
}

TEST(Recog3D_HomographyHoughVerifier, persistence_round_trip)
{
    Ptr<HomographyHoughVerifier> a = HomographyHoughVerifier::create(2., 4., 0.4, 20., 8, 0.5, 3, 7, 5.);
    a->setRestartSupport(25);
    a->setMinVisible(55);
    FileStorage fs(".json", FileStorage::WRITE | FileStorage::MEMORY);
    fs << "v" << "{";
    a->write(fs);
    fs << "}";
    FileStorage in(fs.releaseAndGetString(), FileStorage::READ | FileStorage::MEMORY);
    Ptr<HomographyHoughVerifier> b = HomographyHoughVerifier::create();
    b->read(in["v"]);
    EXPECT_EQ(2., b->getSigma());
    EXPECT_EQ(4., b->getInlierThreshold());
    EXPECT_EQ(0.4, b->getScaleTolerance());
    EXPECT_EQ(20., b->getOrientationTolerance());
    EXPECT_EQ(8, b->getMinInliers());
    EXPECT_EQ(0.5, b->getAcceptFraction());
    EXPECT_EQ(3, b->getMaxIterations());
    EXPECT_EQ(7, b->getMaxFitIterations());
    EXPECT_EQ(5., b->getMaxScaleChange());
    EXPECT_EQ(25, b->getRestartSupport());
    EXPECT_EQ(55, b->getMinVisible());
}

// An H that maps most of the view outside the query leaves few keypoints visible; a
// handful of inliers among them is a large fraction, but not enough to accept on its own.
// The view: 200 keypoints on a grid over 400 x 400 px. H shifts it 340 px left, so 30 of
// them land in the 400 x 400 query, and 10 of those match exactly (query keypoints of
// 7.5 px: the 8 px view keypoints stay above the query's smallest size when mapped).
//! The view of few_visible_keypoints_do_not_accept_alone, with up to `inliers` of its visible keypoints matched.
void shiftedView(int inliers, std::vector<KeyPoint>& train, std::vector<KeyPoint>& query, std::vector<DMatch>& matches)
{
    for (int y = 10; y < 400; y += 40)
        for (int x = 0; x < 400; x += 20)
        {
            train.push_back(KeyPoint((float)x, (float)y, 8.f, 0.f));
            if (x >= 340 && (inliers >= 30 || y == 10 || (x + y) % 80 == 10 || y == 370) &&
                (int)matches.size() < inliers)
            {
                query.push_back(KeyPoint((float)(x - 340), (float)y, 7.5f, 0.f));
                matches.push_back(DMatch((int)query.size() - 1, (int)train.size() - 1, 0, 0.f));
            }
        }
}

TEST(Recog3D_HomographyHoughVerifier, few_visible_keypoints_do_not_accept_alone)
{
    const Size size(400, 400);
    const Matx33d H(1, 0, -340, 0, 1, 0, 0, 0, 1);
    std::vector<KeyPoint> train, query;
    std::vector<DMatch> matches;
    shiftedView(10, train, query, matches);
    ASSERT_EQ(200u, train.size());
    ASSERT_EQ(10u, matches.size());
    std::vector<int> seed(matches.size());
    for (size_t i = 0; i < seed.size(); i++)
        seed[i] = (int)i;
    Ptr<HomographyHoughVerifier> ver = HomographyHoughVerifier::create();
    EXPECT_EQ(40, ver->getMinVisible());
    const Verification floored = ver->verify(query, train, matches, seed, H, size, size);
    ASSERT_EQ(VERIFY_UNDECIDED, floored.decision);
    EXPECT_EQ(10, floored.numInliers);
    EXPECT_DOUBLE_EQ(10. / 40., floored.inlierFraction);  // the floor: 40 keypoints
    ver->setMinVisible(0);
    const Verification unfloored = ver->verify(query, train, matches, seed, H, size, size);
    EXPECT_EQ(VERIFY_ACCEPT, unfloored.decision);
    EXPECT_DOUBLE_EQ(10. / 30., unfloored.inlierFraction);
    EXPECT_THROW(ver->setMinVisible(-1), cv::Exception);

    // A zoom onto that part of the view: all 30 visible keypoints match, and it accepts.
    train.clear();
    query.clear();
    matches.clear();
    shiftedView(30, train, query, matches);
    ASSERT_EQ(30u, matches.size());
    seed.resize(matches.size());
    for (size_t i = 0; i < seed.size(); i++)
        seed[i] = (int)i;
    ver->setMinVisible(40);
    const Verification zoom = ver->verify(query, train, matches, seed, H, size, size);
    EXPECT_EQ(VERIFY_ACCEPT, zoom.decision);
    EXPECT_DOUBLE_EQ(30. / 40., zoom.inlierFraction);
}

}} // namespace
