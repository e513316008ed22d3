// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Small geometric helpers shared by the verifiers: keypoint sanity, projective
// mapping, Hartley normalisation and least-squares similarity. All fixed-size.
#ifndef OPENCV_RECOG3D_GEOMETRY_HPP
#define OPENCV_RECOG3D_GEOMETRY_HPP

#include "precomp.hpp"

namespace cv {
namespace recog3d {

inline bool isFinite(double v) { return std::isfinite(v); }

inline bool isFinite(const Matx33d& M)
{
    for (int i = 0; i < 9; i++)
        if (!std::isfinite(M.val[i]))
            return false;
    return true;
}

//! Whether both sides are positive (Size::area() > 0 overflows int for sizes read from a file).
inline bool hasArea(Size s) { return s.width > 0 && s.height > 0; }

//! A keypoint the Hough and verifiers can use: finite position, positive finite size.
inline bool isUsable(const KeyPoint& k)
{
    return std::isfinite(k.pt.x) && std::isfinite(k.pt.y) && std::isfinite(k.size) && k.size > 0.f &&
           std::isfinite(k.angle);
}

/** Indices (ascending) of the `cap` keypoints with the strongest response; ties keep
the earlier keypoint, so the choice depends only on the input. All when within the cap. */
inline std::vector<int> strongestKeypoints(const std::vector<KeyPoint>& keypoints, int cap)
{
    std::vector<int> idx(keypoints.size());
    for (size_t i = 0; i < idx.size(); i++)
        idx[i] = (int)i;
    if (cap <= 0 || (int)idx.size() <= cap)
        return idx;
    std::stable_sort(idx.begin(), idx.end(),
                     [&](int a, int b) { return keypoints[a].response > keypoints[b].response; });
    idx.resize(cap);
    std::sort(idx.begin(), idx.end());
    return idx;
}

//! The rows `idx` of m, in that order (empty m: empty result).
inline Mat selectRows(const Mat& m, const std::vector<int>& idx)
{
    if (m.empty())
        return Mat();
    Mat out((int)idx.size(), m.cols, m.type());
    for (size_t i = 0; i < idx.size(); i++)
        m.row(idx[i]).copyTo(out.row((int)i));
    return out;
}

//! Keypoint angle in degrees; detectors without orientation report -1, read as 0.
inline double keypointAngle(const KeyPoint& k) { return k.angle < 0.f ? 0. : (double)k.angle; }

//! Wraps an angle difference in degrees into [-180, 180).
inline double wrapDegrees(double a)
{
    a = std::fmod(a + 180., 360.);
    return (a < 0. ? a + 360. : a) - 180.;
}

//! Maps p by H; returns false when the point goes to (or behind) infinity.
inline bool project(const Matx33d& H, const Point2d& p, Point2d& q)
{
    const double w = H(2, 0) * p.x + H(2, 1) * p.y + H(2, 2);
    if (!(std::abs(w) > 1e-12))
        return false;
    q.x = (H(0, 0) * p.x + H(0, 1) * p.y + H(0, 2)) / w;
    q.y = (H(1, 0) * p.x + H(1, 1) * p.y + H(1, 2)) / w;
    return std::isfinite(q.x) && std::isfinite(q.y);
}

/** Jacobian of the projective map at p (pixels); w is the homogeneous depth of p.
Returns false when w is not positive (p maps through the line at infinity). */
inline bool localJacobian(const Matx33d& H, const Point2d& p, Matx22d& J, double* wOut = 0)
{
    const double w = H(2, 0) * p.x + H(2, 1) * p.y + H(2, 2);
    if (wOut)
        *wOut = w;
    if (!(std::abs(w) > 1e-12))
        return false;
    const double u = (H(0, 0) * p.x + H(0, 1) * p.y + H(0, 2)) / w;
    const double v = (H(1, 0) * p.x + H(1, 1) * p.y + H(1, 2)) / w;
    J = Matx22d(H(0, 0) - u * H(2, 0), H(0, 1) - u * H(2, 1), H(1, 0) - v * H(2, 0), H(1, 1) - v * H(2, 1)) * (1. / w);
    return true;
}

//! Hartley normalisation: centroid to the origin, mean distance sqrt(2).
inline Matx33d hartleyTransform(const Point2d* pts, int n)
{
    if (n <= 0)
        return Matx33d::eye();
    Point2d c(0, 0);
    for (int i = 0; i < n; i++)
        c += pts[i];
    c *= 1. / n;
    double d = 0;
    for (int i = 0; i < n; i++)
        d += std::sqrt((pts[i].x - c.x) * (pts[i].x - c.x) + (pts[i].y - c.y) * (pts[i].y - c.y));
    d /= n;
    const double s = d > 1e-12 ? std::sqrt(2.) / d : 1.;
    return Matx33d(s, 0, -s * c.x, 0, s, -s * c.y, 0, 0, 1);
}

//! Similarity scale * R(angle) with R in image coordinates, translation t.
inline Matx33d similarityMatrix(double scale, double angleRad, double tx, double ty)
{
    const double c = scale * std::cos(angleRad), s = scale * std::sin(angleRad);
    return Matx33d(c, -s, tx, s, c, ty, 0, 0, 1);
}

/** Least-squares similarity q = [a -b; b a] p + t over the pairs. Returns false
for fewer than two distinct points. */
inline bool fitSimilarity(const std::vector<Point2d>& p, const std::vector<Point2d>& q, Matx33d& S)
{
    const int n = (int)p.size();
    if (n < 2)
        return false;
    Point2d cp(0, 0), cq(0, 0);
    for (int i = 0; i < n; i++)
    {
        cp += p[i];
        cq += q[i];
    }
    cp *= 1. / n;
    cq *= 1. / n;
    double sxx = 0, a = 0, b = 0;
    for (int i = 0; i < n; i++)
    {
        const Point2d dp = p[i] - cp, dq = q[i] - cq;
        sxx += dp.dot(dp);
        a += dp.x * dq.x + dp.y * dq.y;
        b += dp.x * dq.y - dp.y * dq.x;
    }
    if (!(sxx > 1e-9))
        return false;
    a /= sxx;
    b /= sxx;
    S = Matx33d(a, -b, cq.x - (a * cp.x - b * cp.y), b, a, cq.y - (b * cp.x + a * cp.y), 0, 0, 1);
    return isFinite(S);
}

//! Similarity predicted by one keypoint correspondence (scale ratio, angle difference, position).
inline Matx33d keypointSimilarity(const KeyPoint& train, const KeyPoint& query)
{
    const double s = (double)query.size / train.size;
    const double th = (keypointAngle(query) - keypointAngle(train)) * CV_PI / 180.;
    Matx33d S = similarityMatrix(s, th, 0, 0);
    S(0, 2) = query.pt.x - (S(0, 0) * train.pt.x + S(0, 1) * train.pt.y);
    S(1, 2) = query.pt.y - (S(1, 0) * train.pt.x + S(1, 1) * train.pt.y);
    return S;
}

/** Ratio of the smaller to the larger principal spread of the points (0: collinear
or coincident, 1: isotropic). */
inline double spreadRatio(const std::vector<Point2d>& pts)
{
    const int n = (int)pts.size();
    if (n < 2)
        return 0.;
    Point2d c(0, 0);
    for (const Point2d& p : pts)
        c += p;
    c *= 1. / n;
    double sxx = 0, syy = 0, sxy = 0;
    for (const Point2d& p : pts)
    {
        const Point2d d = p - c;
        sxx += d.x * d.x;
        syy += d.y * d.y;
        sxy += d.x * d.y;
    }
    const double tr = sxx + syy, det = sxx * syy - sxy * sxy;
    if (!(tr > 1e-12))
        return 0.;
    const double disc = std::sqrt(std::max(0., tr * tr / 4 - det));
    const double l1 = tr / 2 + disc, l2 = std::max(0., tr / 2 - disc);
    return std::sqrt(l2 / l1);
}

//! Axis-aligned bounds of the query: the image if known, else the keypoints' bounding box.
inline Rect2d queryBounds(Size querySize, const std::vector<KeyPoint>& keypoints)
{
    if (querySize.width > 0 && querySize.height > 0)
        return Rect2d(-0.5, -0.5, querySize.width, querySize.height);
    double x0 = DBL_MAX, y0 = DBL_MAX, x1 = -DBL_MAX, y1 = -DBL_MAX;
    for (const KeyPoint& k : keypoints)
    {
        if (!isUsable(k))
            continue;
        x0 = std::min(x0, (double)k.pt.x);
        y0 = std::min(y0, (double)k.pt.y);
        x1 = std::max(x1, (double)k.pt.x);
        y1 = std::max(y1, (double)k.pt.y);
    }
    if (x0 > x1)
        return Rect2d(0, 0, 1, 1);
    return Rect2d(x0 - 0.5, y0 - 0.5, x1 - x0 + 1, y1 - y0 + 1);
}

//! Checks the indices of one match against the keypoint lists (throws with the match index).
inline void checkMatch(const DMatch& m, size_t index, size_t nQuery, size_t nTrain)
{
    if (m.queryIdx < 0 || (size_t)m.queryIdx >= nQuery || m.trainIdx < 0 || (size_t)m.trainIdx >= nTrain)
        CV_Error_(Error::StsOutOfRange, ("match %d: queryIdx %d / trainIdx %d out of range (%d query, %d train keypoints)",
                                         (int)index, m.queryIdx, m.trainIdx, (int)nQuery, (int)nTrain));
}

/** One entry per match: its training point p1 and query point p2 in pixels, and `usable` false
where either keypoint is not (isUsable()); fill(entry, queryKeypoint, trainKeypoint) sets the
rest of a usable entry. Throws as checkMatch() does. */
template <typename Entry, typename Fill>
std::vector<Entry> matchPool(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                             const std::vector<DMatch>& matches, Fill fill)
{
    std::vector<Entry> pool(matches.size());
    for (size_t i = 0; i < matches.size(); i++)
    {
        checkMatch(matches[i], i, queryKeypoints.size(), trainKeypoints.size());
        const KeyPoint& q = queryKeypoints[matches[i].queryIdx];
        const KeyPoint& t = trainKeypoints[matches[i].trainIdx];
        Entry& e = pool[i];
        e.usable = isUsable(q) && isUsable(t);
        if (!e.usable)
            continue;
        e.p1 = Point2d(t.pt);
        e.p2 = Point2d(q.pt);
        fill(e, q, t);
    }
    return pool;
}

/** Keeps one entry per query keypoint in `idx` (indices into `matches`): the lowest index,
so that the result does not depend on anything but the input order; `idx` ends ascending.
Sorts the entries themselves, so the cost follows them, not the query's keypoint count. */
inline void keepOnePerQuery(const std::vector<DMatch>& matches, std::vector<int>& idx)
{
    std::sort(idx.begin(), idx.end(), [&](int a, int b) {
        return matches[a].queryIdx != matches[b].queryIdx ? matches[a].queryIdx < matches[b].queryIdx : a < b;
    });
    idx.erase(std::unique(idx.begin(), idx.end(),
                          [&](int a, int b) { return matches[a].queryIdx == matches[b].queryIdx; }),
              idx.end());
    std::sort(idx.begin(), idx.end());
}

//! The seed's indices whose pool entries are usable, distinct and ascending; throws on an index outside the pool.
template <typename Entry> inline std::vector<int> usableSeed(const std::vector<int>& seed, const std::vector<Entry>& pool)
{
    std::vector<int> set;
    set.reserve(seed.size());
    for (int i : seed)
    {
        CV_Check(i, i >= 0 && (size_t)i < pool.size(), "seed index out of range");
        if (pool[i].usable)
            set.push_back(i);
    }
    std::sort(set.begin(), set.end());
    set.erase(std::unique(set.begin(), set.end()), set.end());
    return set;
}

/** Solves A x = b for a symmetric positive definite A with OpenCV's Cholesky (cv::Cholesky,
on the stack). False when A
is not positive definite (a pivot below DBL_EPSILON) or x is not finite (NaN input, which
cv::Cholesky lets through). */
template <int n> inline bool choleskySolve(const Matx<double, n, n>& A, const Vec<double, n>& b, Vec<double, n>& x)
{
    Matx<double, n, n> L = A;
    Vec<double, n> y = b;
    if (!Cholesky(L.val, n * sizeof(double), n, y.val, sizeof(double), 1))
        return false;
    for (int i = 0; i < n; i++)
        if (!std::isfinite(y[i]))
            return false;
    x = y;
    return true;
}

//! F scaled to unit Frobenius norm (a zero F as it is).
inline Matx33d unitFrobenius(const Matx33d& F)
{
    const double n = norm(F);
    return n > 0 ? F * (1. / n) : F;
}

//! [a]x, the cross-product matrix: skew(a) * b = a x b.
inline Matx33d skew(const Vec3d& a) { return Matx33d(0, -a[2], a[1], a[2], 0, -a[0], -a[1], a[0], 0); }

/** Sampson distance of the pair (a, b) to x2^T F x1 = 0, in the units of the points; +inf when
undefined (cv::sampsonDistance gives its square, per pair through InputArrays). */
inline double sampson(const Matx33d& F, const Point2d& a, const Point2d& b)
{
    const Vec3d x1(a.x, a.y, 1), x2(b.x, b.y, 1);
    const Vec3d Fx1 = F * x1, Ftx2 = F.t() * x2;
    const double num = x2.dot(Fx1);
    const double den = Fx1[0] * Fx1[0] + Fx1[1] * Fx1[1] + Ftx2[0] * Ftx2[0] + Ftx2[1] * Ftx2[1];
    return den > 0 ? std::abs(num) / std::sqrt(den) : std::numeric_limits<double>::infinity();
}

//! A set of points, sorted by x, that answers whether a point lies within `radius` of any of them.
class NearPoints
{
public:
    NearPoints(const std::vector<Point2d>& points, double radius) : radius_(radius)
    {
        for (const Point2d& q : points)
            if (std::isfinite(q.x) && std::isfinite(q.y))  // a non-finite point is near nothing
                points_.push_back(q);
        std::sort(points_.begin(), points_.end(), [](const Point2d& a, const Point2d& b) { return a.x < b.x; });
    }
    //! Whether p is within the radius of a point of the set (never, for a non-finite p).
    bool anyWithin(const Point2d& p) const
    {
        auto it = std::lower_bound(points_.begin(), points_.end(), p.x - radius_,
                                   [](const Point2d& q, double x) { return q.x < x; });
        for (; it != points_.end() && it->x <= p.x + radius_; ++it)
            if ((p - *it).dot(p - *it) <= radius_ * radius_)
                return true;
        return false;
    }

private:
    std::vector<Point2d> points_;
    double radius_;
};

//! F = K2^-T [t]x R K1^-1 of the pose X2 = R X1 + t (not normalised).
inline Matx33d fundamentalFromPose(const Matx33d& R, const Vec3d& t, const Matx33d& K1, const Matx33d& K2)
{
    return K2.inv().t() * skew(t) * R * K1.inv();
}

} // namespace recog3d
} // namespace cv

#endif
