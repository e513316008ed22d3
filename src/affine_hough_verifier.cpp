// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Lowe's affine verification (Lowe 2004, 7.4-7.5): least-squares affinity,
// outlier removal and top-down re-collection at half the Hough bin tolerances,
// and the binomial probability model for the decision.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"

namespace cv {
namespace {

using namespace recog3d;

struct PoolEntry
{
    Point2d p1, p2;
    double logScale; // log2(query size / train size)
    double angle;    // query angle - train angle, degrees
    bool usable;
};

//! Least-squares affinity in coordinates centred on the training points; false when degenerate.
bool fitAffine(const std::vector<PoolEntry>& pool, const std::vector<int>& set, Matx33d& A)
{
    if (set.size() < 3)
        return false;
    Point2d c(0, 0);
    for (int i : set)
        c += pool[i].p1;
    c *= 1. / set.size();
    Matx33d M = Matx33d::zeros();
    Vec3d bx(0, 0, 0), by(0, 0, 0);
    for (int i : set)
    {
        const Vec3d r(pool[i].p1.x - c.x, pool[i].p1.y - c.y, 1.);
        M += r * r.t();
        bx += r * pool[i].p2.x;
        by += r * pool[i].p2.y;
    }
    // Collinear or coincident support leaves the 2x2 scatter block singular.
    const double sxx = M(0, 0), syy = M(1, 1), sxy = M(0, 1);
    if (!(sxx * syy - sxy * sxy > 1e-9 * (sxx + syy) * (sxx + syy) + 1e-12))
        return false;
    Vec3d ax, ay;
    if (!choleskySolve(M, bx, ax) || !choleskySolve(M, by, ay))
        return false;
    A = Matx33d(ax[0], ax[1], ax[2] - ax[0] * c.x - ax[1] * c.y, ay[0], ay[1], ay[2] - ay[0] * c.x - ay[1] * c.y, 0, 0, 1);
    return isFinite(A);
}

/** ln Gamma(x). std::lgamma writes the global signgam (POSIX): a data race when queries run
in parallel (ThreadSanitizer found it); lgamma_r, the same function, keeps the sign to itself. */
double logGamma(double x)
{
#ifdef _WIN32
    return std::lgamma(x);
#else
    int sign = 0;
    return ::lgamma_r(x, &sign);
#endif
}

//! log P(X >= k) for X ~ Binomial(n, p), summed in log space.
double logBinomialTail(int n, int k, double p)
{
    if (k <= 0)
        return 0.;
    if (k > n)
        return -std::numeric_limits<double>::infinity();
    p = std::min(std::max(p, 1e-300), 1. - 1e-12);
    const double lp = std::log(p), lq = std::log1p(-p);
    double term = logGamma(n + 1.) - logGamma(k + 1.) - logGamma(n - k + 1.) + k * lp + (n - k) * lq;
    double maxTerm = term, sum = 1.;
    // Terms fall geometrically once j > n p; stop when they no longer matter.
    for (int j = k + 1; j <= n; j++)
    {
        term += std::log((double)(n - j + 1) / j) + lp - lq;
        if (term > maxTerm)
        {
            sum = sum * std::exp(maxTerm - term) + 1.;
            maxTerm = term;
        }
        else
        {
            const double r = std::exp(term - maxTerm);
            sum += r;
            if (r < 1e-17 * sum)
                break;
        }
    }
    return maxTerm + std::log(sum);
}

// The parameters, as RECOG3D_PERSISTED_PARAMETERS takes them.
#define RECOG3D_AFFINE_HOUGH_PARAMETERS(CHECKED, OWN)                                                        \
    CHECKED(int, MinInliers, minInliers_, value >= 3, "an affinity needs at least 3 matches")                \
    CHECKED(double, MinProbability, minProbability_, value >= 0 && value <= 1,                               \
            "minProbability must be in [0, 1]")                                                              \
    CHECKED(double, PriorProbability, prior_, value > 0 && value < 1, "priorProbability must be in (0, 1)")  \
    CHECKED(int, MaxIterations, maxIterations_, value >= 1, "maxIterations must be at least 1")

class AffineHoughVerifierImpl CV_FINAL : public AffineHoughVerifier
{
public:
    AffineHoughVerifierImpl(int minInliers, double minProbability, double priorProbability, int maxIterations,
                            const Ptr<SimilarityHough>& hough)
        : hough_(hough ? hough : SimilarityHough::create())
    {
        setMinInliers(minInliers);
        setMinProbability(minProbability);
        setPriorProbability(priorProbability);
        setMaxIterations(maxIterations);
    }

    Verification verify(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                        const std::vector<DMatch>& matches, const std::vector<int>& seed, Size trainSize,
                        Size querySize, double databaseShare) const CV_OVERRIDE
    {
        Verification res;
        const std::vector<PoolEntry> pool = matchPool<PoolEntry>(
            queryKeypoints, trainKeypoints, matches, [](PoolEntry& e, const KeyPoint& q, const KeyPoint& t) {
                e.logScale = std::log2((double)q.size / t.size);
                e.angle = keypointAngle(q) - keypointAngle(t);
            });
        std::vector<int> set = usableSeed(seed, pool);

        const double maxDim = hasArea(trainSize) ? std::max(trainSize.width, trainSize.height) : 1.;
        Matx33d A;
        std::vector<int> next;
        for (int it = 0; it < maxIterations_; it++)
        {
            if (!fitAffine(pool, set, A))
                return res;
            res.iterations = it + 1;
            collect(pool, matches, A, maxDim, next);
            if (next == set)
                break;
            set.swap(next);
        }
        if ((int)set.size() < 3 || !fitAffine(pool, set, A))
            return res;
        collect(pool, matches, A, maxDim, set);
        if ((int)set.size() < 3)
            return res;

        res.transform = A;
        res.inliers = set;
        res.numInliers = (int)set.size();
        double cost = 0;
        for (int i : set)
        {
            Point2d q;
            project(A, pool[i].p1, q);
            cost += (q - pool[i].p2).dot(q - pool[i].p2);
        }
        res.cost = cost / set.size();

        applyModel(queryKeypoints, trainKeypoints, trainSize, querySize, databaseShare, res);
        return res;
    }

    Verification evaluate(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                          const Matx33d& transform, int numInliers, Size trainSize, Size querySize,
                          double databaseShare) const CV_OVERRIDE
    {
        CV_CheckGE(numInliers, 0, "numInliers must be >= 0");
        Verification res;
        res.transform = transform;
        res.numInliers = numInliers;
        if (!isFinite(transform) || numInliers == 0)
            return res;
        applyModel(queryKeypoints, trainKeypoints, trainSize, querySize, databaseShare, res);
        return res;
    }

    Ptr<SimilarityHough> getHough() const CV_OVERRIDE { return hough_; }
    void setHough(const Ptr<SimilarityHough>& hough) CV_OVERRIDE
    {
        CV_Assert(!hough.empty());
        hough_ = hough;
    }

    RECOG3D_PERSISTED_PARAMETERS(RECOG3D_AFFINE_HOUGH_PARAMETERS, 1)

private:
    /** Lowe's probability model for res.transform and res.numInliers: fills inlierFraction,
    score, probability and decision. The location tolerance follows the transform's local
    scale at the view centre (for an affinity, its 2x2 block). */
    void applyModel(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                    Size trainSize, Size querySize, double databaseShare, Verification& res) const
    {
        const Matx33d& A = res.transform;
        const double maxDim = hasArea(trainSize) ? std::max(trainSize.width, trainSize.height) : 1.;
        const Rect2d bounds = queryBounds(querySize, queryKeypoints);
        int n = 0;
        for (const KeyPoint& k : trainKeypoints)
        {
            Point2d q;
            if (isUsable(k) && project(A, Point2d(k.pt), q) && bounds.contains(q))
                n++;
        }
        n = std::max(n, res.numInliers);
        res.inlierFraction = n ? (double)res.numInliers / n : 0.;
        const double s = localScale(A, Point2d((trainSize.width - 1) * 0.5, (trainSize.height - 1) * 0.5));
        if (!(s > 0) || !std::isfinite(s))
        {
            res.decision = VERIFY_REJECT;
            return;
        }
        const double tol = locationTolerance(maxDim, s);
        const double l = std::min(1., CV_PI * tol * tol / std::max(1., bounds.area()));
        const double r = hough_->getOrientationBin() / 360.;
        const double sc = 0.5;
        const double d = std::min(1., std::max(databaseShare, 1e-12));
        const double logTail = logBinomialTail(n, res.numInliers, d * l * r * sc);
        // P(m|f) = P(m) / (P(m) + P(f|~m) (1 - P(m))); score = log10 of its odds.
        const double logOdds = std::log(prior_) - std::log1p(-prior_) - logTail;
        res.score = logOdds / std::log(10.);
        res.probability = 1. / (1. + std::exp(-logOdds));
        res.decision = (res.probability >= minProbability_ && res.numInliers >= minInliers_) ? VERIFY_ACCEPT
                                                                                            : VERIFY_REJECT;
    }

    //! sqrt |det J| of the transform's Jacobian at p (for an affinity, exactly its 2x2 block's).
    static double localScale(const Matx33d& A, const Point2d& p)
    {
        const double w = A(2, 0) * p.x + A(2, 1) * p.y + A(2, 2);
        if (!(std::abs(w) > 0))
            return 0.;
        const double qx = (A(0, 0) * p.x + A(0, 1) * p.y + A(0, 2)) / w;
        const double qy = (A(1, 0) * p.x + A(1, 1) * p.y + A(1, 2)) / w;
        const double j00 = (A(0, 0) - qx * A(2, 0)) / w, j01 = (A(0, 1) - qx * A(2, 1)) / w;
        const double j10 = (A(1, 0) - qy * A(2, 0)) / w, j11 = (A(1, 1) - qy * A(2, 1)) / w;
        return std::sqrt(std::abs(j00 * j11 - j01 * j10));
    }

    double locationTolerance(double maxDim, double scale) const
    {
        return 0.5 * hough_->getLocationBin() * maxDim * scale;
    }

    //! Top-down matching: every pool match that agrees with A at half the bin tolerances, one per query keypoint.
    void collect(const std::vector<PoolEntry>& pool, const std::vector<DMatch>& matches, const Matx33d& A,
                 double maxDim, std::vector<int>& out) const
    {
        out.clear();
        // A mirror image is no pose of the view: an orientation-reversing affinity has no inliers.
        const double det = A(0, 0) * A(1, 1) - A(0, 1) * A(1, 0);
        if (!(det > 0))
            return;
        const double s = std::sqrt(det);
        const double tol = locationTolerance(maxDim, s);
        const double rot = std::atan2(A(1, 0) - A(0, 1), A(0, 0) + A(1, 1)) * 180. / CV_PI;
        const double logS = std::log2(s), scaleTol = 0.5 * std::log2(hough_->getScaleBin()),
                     angleTol = 0.5 * hough_->getOrientationBin();
        for (size_t i = 0; i < pool.size(); i++)
        {
            const PoolEntry& e = pool[i];
            if (!e.usable)
                continue;
            Point2d q;
            project(A, e.p1, q);
            if ((q - e.p2).dot(q - e.p2) > tol * tol)
                continue;
            if (std::abs(e.logScale - logS) > scaleTol || std::abs(wrapDegrees(e.angle - rot)) > angleTol)
                continue;
            out.push_back((int)i);
        }
        keepOnePerQuery(matches, out);
    }

    // Set by the constructor from create(), where the defaults are.
    int minInliers_;
    double minProbability_, prior_;
    int maxIterations_;
    Ptr<SimilarityHough> hough_;
};

} // namespace

Ptr<AffineHoughVerifier> AffineHoughVerifier::create(int minInliers, double minProbability, double priorProbability,
                                                     int maxIterations, const Ptr<SimilarityHough>& hough)
{
    return makePtr<AffineHoughVerifierImpl>(minInliers, minProbability, priorProbability, maxIterations, hough);
}

} // namespace cv
