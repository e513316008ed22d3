// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Homography verification of one Hough cluster (paper 3.2.1): seed similarity,
// damped Levenberg-Marquardt, re-collection of inliers in location, scale and
// orientation from the whole pool, validity checks, three-way decision.
#include "precomp.hpp"
#include "geometry.hpp"
#include "damped_cost.hpp"
#include "persistence.hpp"

namespace cv {
namespace {

using namespace recog3d;

// Below this many seed matches the first round fits only the affine part: eight
// unknowns would bend to the noise of a handful of points.
const int kAffineFirstBelow = 12;
// Inlier support thinner than this (minor/major spread) counts as collinear.
const double kMinSpread = 0.02;
// A restart fits its first round to at most this many matches of its half (every
// k-th of them): enough to find its basin; 64 worsened the real sets' poses (doc/notes.md).
const int kRestartSample = 128;
// The first fit's first round fits at most this many matches of the seed (every k-th),
// and a restart's later rounds at most this many of the matches it collects; the first
// fit's later rounds fit every match collected, and a restart that wins with more
// inliers than this is fitted again on all of them. A quarter fewer instructions on large
// supports, no 3D detection lost on the real sets (doc/notes.md).
const int kFitSample = 256;
// A fit with fewer than minInliers points within the inlier threshold when it first
// has this many steps behind it, near Gauss-Newton, is given up (FitAbandon): a Hough
// bin of chance votes otherwise creeps on to maxFitIterations. Fewer steps lost fits that
// converge late (doc/notes.md).
const int kAbandonAfterSteps = 10;

/** One match of the pool. Only what every match needs is computed up front; the
normalised coordinates (gather()) and the orientations (collect()) are
derived where they are used, for the few matches that get there: in recognition most
pools belong to wrong views and are rejected after one or two passes. */
struct PoolEntry
{
    Point2d p1, p2;              // pixels
    double scaleRatio;           // query size / train size
    double trainAngle, queryAngle; // degrees
    bool usable;
    // Derived by collect() the first time an entry gets that far, then reused in later
    // rounds: the unit orientation vectors.
    mutable bool hasDirs = false;
    mutable Vec2d trainDir, queryDir;

    void directions(Vec2d& train, Vec2d& query) const
    {
        if (!hasDirs)
        {
            const double ta = trainAngle * CV_PI / 180., qa = queryAngle * CV_PI / 180.;
            trainDir = Vec2d(std::cos(ta), std::sin(ta));
            queryDir = Vec2d(std::cos(qa), std::sin(qa));
            hasDirs = true;
        }
        train = trainDir;
        query = queryDir;
    }
};

// The parameters, as RECOG3D_PERSISTED_PARAMETERS takes them.
#define RECOG3D_HOMOGRAPHY_HOUGH_PARAMETERS(CHECKED, OWN)                                                    \
    CHECKED(double, Sigma, sigma_, value > 0, "sigma must be positive")                                      \
    CHECKED(double, InlierThreshold, threshold_, value > 0, "inlierThreshold must be positive")              \
    CHECKED(double, ScaleTolerance, scaleTol_, value > 0, "scaleTolerance must be positive")                 \
    CHECKED(double, OrientationTolerance, orientTol_, value >= 0,                                            \
            "orientationTolerance must be >= 0 (0 disables the check)")                                      \
    CHECKED(int, MinInliers, minInliers_, value >= 4, "a homography needs at least 4 inliers")               \
    CHECKED(double, AcceptFraction, acceptFraction_, value >= 0 && value <= 1,                               \
            "acceptFraction must be in [0, 1]")                                                              \
    CHECKED(int, MaxIterations, maxIterations_, value >= 1, "maxIterations must be at least 1")              \
    CHECKED(int, MaxFitIterations, maxFitIterations_, value >= 1, "maxFitIterations must be at least 1")     \
    CHECKED(double, MaxScaleChange, maxScaleChange_, value >= 1, "maxScaleChange must be >= 1")              \
    CHECKED(int, RestartSupport, restartSupport_, value >= 0,                                                \
            "restartSupport must be >= 0 (0 disables the restarts)")                                         \
    CHECKED(int, MinVisible, minVisible_, value >= 0, "minVisible must be >= 0")

class HomographyHoughVerifierImpl CV_FINAL : public HomographyHoughVerifier
{
public:
    HomographyHoughVerifierImpl(double sigma, double inlierThreshold, double scaleTolerance,
                                double orientationTolerance, int minInliers, double acceptFraction, int maxIterations,
                                int maxFitIterations, double maxScaleChange)
    {
        setSigma(sigma);
        setInlierThreshold(inlierThreshold);
        setScaleTolerance(scaleTolerance);
        setOrientationTolerance(orientationTolerance);
        setMinInliers(minInliers);
        setAcceptFraction(acceptFraction);
        setMaxIterations(maxIterations);
        setMaxFitIterations(maxFitIterations);
        setMaxScaleChange(maxScaleChange);
    }

    Verification verify(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                        const std::vector<DMatch>& matches, const std::vector<int>& seed, const Matx33d& seedTransform,
                        Size trainSize, Size querySize) const CV_OVERRIDE
    {
        Verification res;
        std::vector<Point2d> all1, all2;
        const std::vector<PoolEntry> pool = matchPool<PoolEntry>(
            queryKeypoints, trainKeypoints, matches, [&](PoolEntry& e, const KeyPoint& q, const KeyPoint& t) {
                e.scaleRatio = (double)q.size / t.size;
                e.trainAngle = keypointAngle(t);
                e.queryAngle = keypointAngle(q);
                all1.push_back(e.p1);
                all2.push_back(e.p2);
            });
        std::vector<int> set = usableSeed(seed, pool);
        // Fewer usable matches than minInliers can only be rejected, and are, without a fit.
        if (set.empty() || !isFinite(seedTransform) || (int)all1.size() < minInliers_)
            return res;

        const Matx33d T1 = hartleyTransform(all1.data(), (int)all1.size());
        const Matx33d T2 = hartleyTransform(all2.data(), (int)all2.size());
        const double pxPerUnit = 1. / T2(0, 0);

        Matx33d H0;
        if (!initialTransform(pool, set, seedTransform, queryKeypoints, trainKeypoints, matches, H0))
            return res;
        HomographyParams h;
        if (!matrixToParams(T2 * H0 * T1.inv(), h))
            return res;

        std::vector<int> inliers = set;
        thinOut(inliers, kFitSample);
        int iterations = refine(pool, matches, T1, T2, pxPerUnit, (int)set.size() < kAffineFirstBelow, h, inliers);
        // Restarts from each half of a large support, kept when they score better
        // (truncated quadratic loss over the whole pool, as MSAC): a broad Hough bin can
        // mix two nearby surfaces, and one fit then bends to both. On graf1->graf3 the
        // pavement below the wall pulled in 121 wrong matches this way.
        // The same when a large seed collapsed to a small support (less than half of it):
        // then the fit to the mixture bent to neither surface, and the halves of the seed
        // are tried (a box corner: both faces fall into one bin).
        const bool largeSupport = (int)inliers.size() >= restartSupport_;
        const bool collapsedSeed = (int)set.size() >= restartSupport_ && 2 * inliers.size() < set.size();
        if (restartSupport_ > 0 && (largeSupport || collapsedSeed))
        {
            const std::vector<int> first = inliers;
            double best = poolLoss(pool, T1, T2, h);
            bool restartWon = false;
            std::vector<int> halves[2];
            splitSupport(pool, largeSupport ? inliers : set, halves[0], halves[1]);
            for (std::vector<int>& half : halves)
            {
                thinOut(half, kRestartSample);
                HomographyParams hr = h;
                iterations += refine(pool, matches, T1, T2, pxPerUnit, false, hr, half, &first, kFitSample);
                const double loss = poolLoss(pool, T1, T2, hr);
                if ((int)half.size() >= minInliers_ && loss < best && !sameBasin(half, first))
                {
                    best = loss;
                    h = hr;
                    inliers.swap(half);
                    restartWon = true;
                }
            }
            if (restartWon && (int)inliers.size() > kFitSample)
                iterations += refine(pool, matches, T1, T2, pxPerUnit, false, h, inliers);
        }
        set.swap(inliers);
        res.iterations = iterations;
        Matx33d H = T2.inv() * paramsToMatrix(h) * T1;
        // `set` now holds the inliers of the final H.
        if ((int)set.size() < minInliers_ || !isFinite(H))
            return res;
        // The fit keeps w > 0 on its support; check validity in that sign, normalise after.
        if (!isValid(H, pool, set, trainSize, trainKeypoints) || !(std::abs(H(2, 2)) > 1e-12 * norm(H)))
            return res;
        H *= 1. / H(2, 2);

        res.transform = H;
        res.inliers = set;
        res.numInliers = (int)set.size();
        std::vector<Point2d> b1, b2;
        gather(pool, set, T1, T2, b1, b2);
        res.cost = dampedCost(h, b1.data(), b2.data(), (int)b1.size(), pxPerUnit, sigma_) / (2. * set.size());
        const int visible = countVisible(H, trainKeypoints, queryKeypoints, querySize);
        res.inlierFraction = (double)res.numInliers / std::max(std::max(visible, minVisible_), res.numInliers);
        res.score = res.numInliers;
        res.decision = res.inlierFraction >= acceptFraction_ ? VERIFY_ACCEPT : VERIFY_UNDECIDED;
        return res;
    }

    RECOG3D_PERSISTED_PARAMETERS(RECOG3D_HOMOGRAPHY_HOUGH_PARAMETERS, 1)

private:
    //! The caller's seed, or the least-squares similarity of the seed matches.
    static bool initialTransform(const std::vector<PoolEntry>& pool, const std::vector<int>& set,
                                 const Matx33d& seedTransform, const std::vector<KeyPoint>& queryKeypoints,
                                 const std::vector<KeyPoint>& trainKeypoints, const std::vector<DMatch>& matches,
                                 Matx33d& H)
    {
        if (norm(seedTransform) > 0)
        {
            H = seedTransform;
            return std::abs(determinant(H)) > 1e-12 * std::pow(norm(H), 3);
        }
        std::vector<Point2d> a, b;
        for (int i : set)
        {
            a.push_back(pool[i].p1);
            b.push_back(pool[i].p2);
        }
        if (fitSimilarity(a, b, H))
            return true;
        const DMatch& m = matches[set[0]];
        H = keypointSimilarity(trainKeypoints[m.trainIdx], queryKeypoints[m.queryIdx]);
        return isFinite(H);
    }

    /** Training keypoints that H maps inside the query at a scale the query's detector
    reaches (at least the 5th percentile of the query keypoint sizes): the ones that
    could have matched. Small training features vanish when the object shrinks. */
    static int countVisible(const Matx33d& H, const std::vector<KeyPoint>& trainKeypoints,
                            const std::vector<KeyPoint>& queryKeypoints, Size querySize)
    {
        std::vector<float> sizes;
        sizes.reserve(queryKeypoints.size());
        for (const KeyPoint& k : queryKeypoints)
            if (isUsable(k))
                sizes.push_back(k.size);
        float minSize = 0.f;
        if (!sizes.empty())
        {
            std::nth_element(sizes.begin(), sizes.begin() + sizes.size() / 20, sizes.end());
            minSize = sizes[sizes.size() / 20];
        }
        const Rect2d bounds = queryBounds(querySize, queryKeypoints);
        int visible = 0;
        for (const KeyPoint& k : trainKeypoints)
        {
            Point2d q;
            Matx22d J;
            if (!isUsable(k) || !project(H, Point2d(k.pt), q) || !bounds.contains(q) ||
                !localJacobian(H, Point2d(k.pt), J))
                continue;
            const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
            if (det > 0 && k.size * std::sqrt(det) >= minSize)
                visible++;
        }
        return visible;
    }

    //! Inliers of H in location, scale and (optionally) orientation; one per query keypoint.
    void collect(const std::vector<PoolEntry>& pool, const std::vector<DMatch>& matches, const Matx33d& H,
                 std::vector<int>& out) const
    {
        out.clear();
        const double thr2 = threshold_ * threshold_;
        const double cosTol = std::cos(orientTol_ * CV_PI / 180.);
        // |log2 sqrt(det) - log2(scaleRatio)| <= scaleTol, without a logarithm per match.
        const double scaleBand = std::exp2(2. * scaleTol_);
        for (size_t i = 0; i < pool.size(); i++)
        {
            const PoolEntry& e = pool[i];
            if (!e.usable)
                continue;
            Point2d q;
            if (!project(H, e.p1, q) || (q - e.p2).dot(q - e.p2) > thr2)
                continue;
            Matx22d J;
            double w;
            if (!localJacobian(H, e.p1, J, &w) || w <= 0)
                continue;
            const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
            const double squaredRatio = e.scaleRatio * e.scaleRatio;
            if (!(det >= squaredRatio / scaleBand && det <= squaredRatio * scaleBand))
                continue;
            if (orientTol_ > 0)
            {
                Vec2d trainDir, queryDir;
                e.directions(trainDir, queryDir);
                const Vec2d d = J * trainDir;
                const double len = std::sqrt(d.dot(d));
                const double c = (d[0] * queryDir[0] + d[1] * queryDir[1]) / len;
                if (!(c >= cosTol))
                    continue;
            }
            out.push_back((int)i);
        }
        keepOnePerQuery(matches, out);
    }

    /** Outer iterations: fit to `set`, re-collect the inliers of the fit from the pool,
    until the set no longer changes (or is in the basin of `known`, a solution found before).
    `fitSample` > 0: each round fits at most that many matches of `set` (every k-th).
    Returns the iterations run; `set` receives the inliers of the final `h`. */
    int refine(const std::vector<PoolEntry>& pool, const std::vector<DMatch>& matches, const Matx33d& T1,
               const Matx33d& T2, double pxPerUnit, bool affineFirst, HomographyParams& h, std::vector<int>& set,
               const std::vector<int>* known = 0, int fitSample = 0) const
    {
        std::vector<Point2d> b1, b2;
        std::vector<int> next, sample;
        next.reserve(pool.size());
        int it = 0;
        // The first round starts heavily damped from the seed; each later round starts
        // with the damping the previous one ended with, near the minimum of an almost
        // equal set. The affine-only first round's damping does not carry over.
        double damping = -1;
        FitAbandon abandon;
        abandon.minPoints = minInliers_;
        abandon.radiusPx = threshold_;
        abandon.afterSteps = kAbandonAfterSteps;
        while (it < maxIterations_)
        {
            if (fitSample > 0 && (int)set.size() > fitSample)
            {
                sample = set;
                thinOut(sample, fitSample);
                gather(pool, sample, T1, T2, b1, b2);
            }
            else
                gather(pool, set, T1, T2, b1, b2);
            const bool affineOnly = affineFirst && it == 0;
            minimiseDampedCost(h, b1.data(), b2.data(), (int)b1.size(), pxPerUnit, sigma_, maxFitIterations_,
                               affineOnly, 0, affineOnly ? 0 : &damping, abandon);
            it++;
            collect(pool, matches, T2.inv() * paramsToMatrix(h) * T1, next);
            const bool same = next == set || (known && sameBasin(next, *known));
            set.swap(next);
            if (same || (int)set.size() < minInliers_)
                break;
        }
        return it;
    }

    //! Sorted index sets that differ in at most 10% of `b` (and at least 2 elements may differ).
    static bool sameBasin(const std::vector<int>& a, const std::vector<int>& b)
    {
        const size_t allowed = std::max<size_t>(2, b.size() / 10);
        size_t i = 0, j = 0, diff = 0;
        while ((i < a.size() || j < b.size()) && diff <= allowed)
        {
            if (j == b.size() || (i < a.size() && a[i] < b[j]))
                i++, diff++;
            else if (i == a.size() || b[j] < a[i])
                j++, diff++;
            else
                i++, j++;
        }
        return diff <= allowed;
    }

    //! The Hartley-normalised points of `set` (T1: training view, T2: query).
    static void gather(const std::vector<PoolEntry>& pool, const std::vector<int>& set, const Matx33d& T1,
                       const Matx33d& T2, std::vector<Point2d>& b1, std::vector<Point2d>& b2)
    {
        b1.resize(set.size());
        b2.resize(set.size());
        for (size_t k = 0; k < set.size(); k++)
        {
            project(T1, pool[set[k]].p1, b1[k]);
            project(T2, pool[set[k]].p2, b2[k]);
        }
    }

    //! Sum over the usable pool of min(d^2, t^2) / t^2, d the transfer error in pixels.
    double poolLoss(const std::vector<PoolEntry>& pool, const Matx33d& T1, const Matx33d& T2,
                    const HomographyParams& h) const
    {
        const Matx33d H = T2.inv() * paramsToMatrix(h) * T1;
        const double t2 = threshold_ * threshold_;
        double loss = 0;
        for (const PoolEntry& e : pool)
        {
            if (!e.usable)
                continue;
            Point2d q;
            loss += project(H, e.p1, q) ? std::min((q - e.p2).dot(q - e.p2), t2) / t2 : 1.;
        }
        return loss;
    }

    //! Keeps at most `n` elements of `set`, evenly spaced.
    static void thinOut(std::vector<int>& set, int n)
    {
        if ((int)set.size() <= n)
            return;
        const double stride = (double)set.size() / n;
        for (int k = 0; k < n; k++)
            set[k] = set[(size_t)(k * stride)];
        set.resize(n);
    }

    //! Splits a support at the median of its training points along their major axis.
    static void splitSupport(const std::vector<PoolEntry>& pool, const std::vector<int>& set, std::vector<int>& a,
                             std::vector<int>& b)
    {
        Point2d mean(0, 0);
        for (int i : set)
            mean += pool[i].p1;
        mean *= 1. / set.size();
        double sxx = 0, sxy = 0, syy = 0;
        for (int i : set)
        {
            const Point2d d = pool[i].p1 - mean;
            sxx += d.x * d.x;
            sxy += d.x * d.y;
            syy += d.y * d.y;
        }
        const double angle = 0.5 * std::atan2(2 * sxy, sxx - syy);
        const Point2d axis(std::cos(angle), std::sin(angle));
        std::vector<std::pair<double, int> > order;
        order.reserve(set.size());
        for (int i : set)
            order.emplace_back((pool[i].p1 - mean).dot(axis), i);
        std::sort(order.begin(), order.end());
        a.clear();
        b.clear();
        for (size_t k = 0; k < order.size(); k++)
            (k < order.size() / 2 ? a : b).push_back(order[k].second);
        std::sort(a.begin(), a.end());
        std::sort(b.begin(), b.end());
    }

    //! Degeneracy checks on the final model and its support.
    bool isValid(const Matx33d& H, const std::vector<PoolEntry>& pool, const std::vector<int>& set, Size trainSize,
                 const std::vector<KeyPoint>& trainKeypoints) const
    {
        std::vector<Point2d> a, b;
        a.reserve(set.size());
        b.reserve(set.size());
        for (int i : set)
        {
            a.push_back(pool[i].p1);
            b.push_back(pool[i].p2);
        }
        if (spreadRatio(a) < kMinSpread || spreadRatio(b) < kMinSpread)
            return false;
        // Over the whole training view: no flip, no crossing of the line at infinity,
        // bounded change of the local scale.
        Rect2d r;
        if (hasArea(trainSize))
            r = Rect2d(0, 0, trainSize.width - 1, trainSize.height - 1);
        else
        {
            std::vector<KeyPoint> kp(trainKeypoints);
            std::vector<Point2f> pts;
            KeyPoint::convert(kp, pts);
            const Rect bb = boundingRect(pts);
            r = Rect2d(bb.x, bb.y, std::max(bb.width - 1, 1), std::max(bb.height - 1, 1));
        }
        const Point2d corners[4] = { Point2d(r.x, r.y), Point2d(r.x + r.width, r.y),
                                     Point2d(r.x + r.width, r.y + r.height), Point2d(r.x, r.y + r.height) };
        double minDet = DBL_MAX, maxDet = 0;
        for (const Point2d& c : corners)
        {
            Matx22d J;
            double w;
            if (!localJacobian(H, c, J, &w) || !(w > 0))
                return false;
            const double det = J(0, 0) * J(1, 1) - J(0, 1) * J(1, 0);
            if (!(det > 0))
                return false;
            minDet = std::min(minDet, det);
            maxDet = std::max(maxDet, det);
        }
        return std::sqrt(maxDet / minDet) <= maxScaleChange_;
    }

    // Set by the constructor from create(), where their defaults are.
    double sigma_, threshold_, scaleTol_, orientTol_;
    int minInliers_;
    double acceptFraction_;
    int maxIterations_, maxFitIterations_;
    double maxScaleChange_;
    // Not in create().
    int restartSupport_ = 40;
    int minVisible_ = 40;
};

} // namespace

Ptr<HomographyHoughVerifier> HomographyHoughVerifier::create(double sigma, double inlierThreshold,
                                                             double scaleTolerance, double orientationTolerance,
                                                             int minInliers, double acceptFraction, int maxIterations,
                                                             int maxFitIterations, double maxScaleChange)
{
    return makePtr<HomographyHoughVerifierImpl>(sigma, inlierThreshold, scaleTolerance, orientationTolerance,
                                                minInliers, acceptFraction, maxIterations, maxFitIterations,
                                                maxScaleChange);
}

} // namespace cv
