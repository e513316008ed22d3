// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The second-plane search of the two-plane check: masking H1's inliers, the candidate
// seeds of later Hough bins, and a USAC seed on what is left.
#include "precomp.hpp"
#include "geometry.hpp"
#include "two_plane.hpp"

namespace cv {
namespace recog3d {
namespace {

// The robust second seed: USAC_FAST (the same kusvod2 3D detections as USAC_MAGSAC, median
// time per pair 9.2 ms against 18.3 ms; 8.0 ms without the seed), its inlier threshold (px), the
// fewest matches left after masking to try it on, and the fewest inliers that make a seed.
const int kRobustSeedMethod = USAC_FAST;
const double kRobustSeedThresholdPx = 3.;
const int kRobustSeedMinMatches = 12;
const int kRobustSeedMinInliers = 6;

/** Fits H2 from `seed` (indices into the masked pool) and evaluates it with H1. Keeps the
most informative answer in `best` (consistent, else inconsistent, else no evidence);
true when the pair is consistent. */
bool trySecond(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
               const std::vector<DMatch>& pool, const std::vector<int>& toGlobal, const std::vector<int>& seed,
               const Matx33d& seedTransform, const Verification& first, const std::vector<Point2d>& in1,
               const std::vector<Point2d>& in2, const HomographyHoughVerifier& verifier, Size trainSize,
               Size querySize, const TwoPlaneThresholds& thresholds, TwoPlaneResult& best)
{
    const Verification second =
        verifier.verify(queryKeypoints, trainKeypoints, pool, seed, seedTransform, trainSize, querySize);
    if (second.decision == VERIFY_REJECT)
        return false;
    std::vector<Point2d> a(in1), b(in2);
    std::vector<int> inliers2;
    for (int i : second.inliers)
    {
        const DMatch& m = pool[i];
        a.push_back(Point2d(trainKeypoints[m.trainIdx].pt));
        b.push_back(Point2d(queryKeypoints[m.queryIdx].pt));
        inliers2.push_back(toGlobal[i]);
    }
    TwoPlaneResult r = checkTwoPlanes(first.transform, second.transform, a, b, thresholds);
    r.inliers2 = inliers2;
    const bool consistent = r.decision == TWO_PLANE_CONSISTENT;
    // An inconsistent pair beats "no evidence"; a consistent one beats both.
    if (consistent || best.decision == TWO_PLANE_NO_3D_EVIDENCE)
        best = r;
    return consistent;
}

/** USAC on the masked pool's finite matches: the inliers of the dominant remaining
plane as a seed (indices into the pool) and its homography; false when too few are left. */
bool robustSeed(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                const std::vector<DMatch>& pool, std::vector<int>& seed, Matx33d& H)
{
    std::vector<Point2f> a, b;
    std::vector<int> index;
    for (size_t i = 0; i < pool.size(); i++)
    {
        const Point2f p = trainKeypoints[pool[i].trainIdx].pt, q = queryKeypoints[pool[i].queryIdx].pt;
        if (!std::isfinite(p.x) || !std::isfinite(p.y) || !std::isfinite(q.x) || !std::isfinite(q.y))
            continue;
        a.push_back(p);
        b.push_back(q);
        index.push_back((int)i);
    }
    if ((int)a.size() < kRobustSeedMinMatches)
        return false;
    std::vector<uchar> mask;
    const Mat Hm = findHomography(a, b, kRobustSeedMethod, kRobustSeedThresholdPx, mask);
    if (Hm.empty() || mask.size() != a.size())
        return false;
    seed.clear();
    for (size_t i = 0; i < mask.size(); i++)
        if (mask[i])
            seed.push_back(index[i]);
    H = Matx33d(Hm);
    return (int)seed.size() >= kRobustSeedMinInliers && isFinite(H);
}

} // namespace

TwoPlaneResult searchSecondPlane(const std::vector<KeyPoint>& queryKeypoints,
                                 const std::vector<KeyPoint>& trainKeypoints, const std::vector<DMatch>& matches,
                                 const Verification& first, const std::vector<std::vector<int> >& candidates,
                                 const HomographyHoughVerifier& verifier, Size trainSize, Size querySize,
                                 const SecondPlaneSearch& search, const TwoPlaneThresholds& thresholds)
{
    TwoPlaneResult best;
    best.H1 = first.transform;
    best.flags = TWO_PLANE_NO_SECOND;
    if (first.inliers.empty())
        return best;

    // Mask an epsilon region around every H1 inlier, in both images.
    // H1's inlier points: masked below, and the first half of every pair evaluated.
    std::vector<Point2d> in1, in2;
    for (int i : first.inliers)
    {
        checkMatch(matches[i], i, queryKeypoints.size(), trainKeypoints.size());
        in1.push_back(Point2d(trainKeypoints[matches[i].trainIdx].pt));
        in2.push_back(Point2d(queryKeypoints[matches[i].queryIdx].pt));
    }
    const NearPoints near1(in1, search.maskRadius), near2(in2, search.maskRadius);
    std::vector<int> toLocal(matches.size(), -1);
    std::vector<DMatch> pool;
    std::vector<int> toGlobal;
    for (size_t i = 0; i < matches.size(); i++)
    {
        checkMatch(matches[i], i, queryKeypoints.size(), trainKeypoints.size());
        const Point2d a(trainKeypoints[matches[i].trainIdx].pt), b(queryKeypoints[matches[i].queryIdx].pt);
        if (near1.anyWithin(a) || near2.anyWithin(b))
            continue;
        toLocal[i] = (int)pool.size();
        pool.push_back(matches[i]);
        toGlobal.push_back((int)i);
    }

    int tried = 0;
    // Overlapping Hough bins often leave the same seed once H1's inliers are masked; its
    // verification would repeat the earlier one's outcome (rejected, or inconsistent and
    // so no better than `best`), so a repeated seed still counts as tried but is skipped.
    std::vector<std::vector<int> > verifiedSeeds;
    for (const std::vector<int>& cand : candidates)
    {
        if (tried >= search.maxSecondClusters)
            break;
        std::vector<int> seed;
        for (int i : cand)
        {
            CV_Check(i, i >= 0 && (size_t)i < matches.size(), "candidate index out of range");
            if (toLocal[i] >= 0)
                seed.push_back(toLocal[i]);
        }
        if ((int)seed.size() < 3)
            continue;
        tried++;
        if (std::find(verifiedSeeds.begin(), verifiedSeeds.end(), seed) != verifiedSeeds.end())
            continue;
        verifiedSeeds.push_back(seed);
        const bool consistent = trySecond(queryKeypoints, trainKeypoints, pool, toGlobal, seed, Matx33d::zeros(),
                                          first, in1, in2, verifier, trainSize, querySize, thresholds, best);
        best.secondSeeds = (int)verifiedSeeds.size();
        if (consistent)
            return best;
    }
    // Beyond the Hough bins: the dominant plane of what is left of the view's matches.
    std::vector<int> seed;
    Matx33d seedH;
    if (search.robustSecondSeed && robustSeed(queryKeypoints, trainKeypoints, pool, seed, seedH) &&
        std::find(verifiedSeeds.begin(), verifiedSeeds.end(), seed) == verifiedSeeds.end())
    {
        trySecond(queryKeypoints, trainKeypoints, pool, toGlobal, seed, seedH, first, in1, in2, verifier,
                  trainSize, querySize, thresholds, best);
        best.secondSeeds = (int)verifiedSeeds.size() + 1;
    }
    return best;
}

} // namespace recog3d
} // namespace cv
