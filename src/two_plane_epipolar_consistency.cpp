// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Two-plane epipolar consistency (paper 3.2.2). With H_i = A + e' v_i^T for two
// planes, G = H2^-1 H1 = I + H2^-1 e' (v1 - v2)^T has a double eigenvalue (the
// points of the planes' intersection line) and a single one whose eigenvector is
// the epipole e in image 1; H_i e ~ e' and F = [H_i e]x H_i. Eigenvalues come
// from the characteristic cubic so that a complex pair (noise splitting the
// double eigenvalue) is handled explicitly.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"
#include "pose_refinement.hpp"

#include <complex>
#include <opencv2/core/utils/logger.hpp>

namespace cv {
namespace {

using namespace recog3d;

typedef std::complex<double> Complex;

// Robust scale (Ceres' Cauchy loss) and minimum gate (OpenGV) of the pose refinement, px.
const double kRefineScalePx = 1.;
// computePose() picks E's decomposition by the cheirality vote of at most this many of
// the points (evenly spaced).
const size_t kPoseVotePoints = 256;
// 2: maxRelativeError, robustSecondSeed (a format-1 node loads with their defaults).
const int kFormatVersion = 2;
// The robust second seed: USAC_FAST (the same kusvod2 3D detections as USAC_MAGSAC, median
// time per pair 9.2 ms against 18.3 ms; 8.0 ms without the seed), its inlier threshold (px), the
// fewest matches left after masking to try it on, and the fewest inliers that make a seed.
const int kRobustSeedMethod = USAC_FAST;
const double kRobustSeedThresholdPx = 3.;
const int kRobustSeedMinMatches = 12;
const int kRobustSeedMinInliers = 6;

/** Stand-ins for missing points: a 3 x 3 grid over the view, once mapped by H1 and once by
H2, so that the normalisation (and so Eq. 7) does not depend on whether points were given. */
void viewGridPoints(const Matx33d& H1, const Matx33d& H2, Size trainSize, std::vector<Point2d>& p1,
                    std::vector<Point2d>& p2)
{
    for (int k = 0; k < 2; k++)
        for (int y = 0; y < 3; y++)
            for (int x = 0; x < 3; x++)
            {
                const Point2d a(x * (trainSize.width - 1) * 0.5, y * (trainSize.height - 1) * 0.5);
                Point2d b;
                if (!project(k == 0 ? H1 : H2, a, b))
                    continue;
                p1.push_back(a);
                p2.push_back(b);
            }
}

//! Scales H to determinant 1 (sign kept positive); false when H is nearly singular.
bool unitDeterminant(Matx33d& H)
{
    const double n = norm(H);
    const double d = determinant(H);
    if (!(n > 0) || !(std::abs(d) > 1e-10 * n * n * n))
        return false;
    H *= 1. / std::cbrt(d);
    return true;
}

//! Eigenvalues of a real 3x3 matrix from its characteristic polynomial.
void eigenvalues3(const Matx33d& G, Complex lambda[3])
{
    const double c2 = trace(G);
    const double c1 = G(0, 0) * G(1, 1) - G(0, 1) * G(1, 0) + G(0, 0) * G(2, 2) - G(0, 2) * G(2, 0) +
                      G(1, 1) * G(2, 2) - G(1, 2) * G(2, 1);
    const double c0 = determinant(G);
    Vec4d coeffs(1., -c2, c1, -c0);
    Vec3d roots;
    const int n = solveCubic(coeffs, roots);
    if (n >= 3)
    {
        for (int i = 0; i < 3; i++)
            lambda[i] = Complex(roots[i], 0);
        return;
    }
    // One real root r; the other two solve x^2 - (c2 - r) x + c0 / r = 0.
    const double r = roots[0];
    const double sum = c2 - r, prod = std::abs(r) > 1e-300 ? c0 / r : 0.;
    const Complex disc = std::sqrt(Complex(sum * sum / 4 - prod, 0));
    lambda[0] = Complex(r, 0);
    lambda[1] = sum / 2 + disc;
    lambda[2] = sum / 2 - disc;
}

//! Null vector of (G - lambda I): the largest cross product of two of its rows.
Vec3d nullVector(const Matx33d& G, double lambda)
{
    const Matx33d M = G - lambda * Matx33d::eye();
    const Vec3d r0(M(0, 0), M(0, 1), M(0, 2)), r1(M(1, 0), M(1, 1), M(1, 2)), r2(M(2, 0), M(2, 1), M(2, 2));
    Vec3d best = r0.cross(r1);
    const Vec3d c1 = r0.cross(r2), c2 = r1.cross(r2);
    if (norm(c1) > norm(best))
        best = c1;
    if (norm(c2) > norm(best))
        best = c2;
    const double n = norm(best);
    return n > 0 ? best * (1. / n) : Vec3d(0, 0, 0);
}

Matx33d unitFrobenius(const Matx33d& F)
{
    const double n = norm(F);
    return n > 0 ? F * (1. / n) : F;
}

double symmetricPartNorm(const Matx33d& H, const Matx33d& F) { return norm(H.t() * F + F.t() * H); }

//! Sign convention for reported F: the entry of largest magnitude is positive.
Matx33d canonicalSign(const Matx33d& F)
{
    int k = 0;
    for (int i = 1; i < 9; i++)
        if (std::abs(F.val[i]) > std::abs(F.val[k]))
            k = i;
    return F.val[k] < 0 ? -F : F;
}


void toPoints(InputArray in, std::vector<Point2d>& out)
{
    out.clear();
    if (in.empty())
        return;
    Mat m = in.getMat();
    CV_Check(m.depth(), m.depth() == CV_32F || m.depth() == CV_64F, "points must be CV_32F or CV_64F");
    Mat d;
    m.convertTo(d, CV_64F);
    if (d.channels() == 2)
        d = d.reshape(1, (int)d.total());
    CV_Check(d.cols, d.cols == 2, "points must be Nx2 or N x 1 x 2-channel");
    out.resize(d.rows);
    for (int i = 0; i < d.rows; i++)
        out[i] = Point2d(d.at<double>(i, 0), d.at<double>(i, 1));
}

class TwoPlaneEpipolarConsistencyImpl CV_FINAL : public TwoPlaneEpipolarConsistency
{
public:
    TwoPlaneEpipolarConsistencyImpl(double maxError, double minEigenGap, int maxSecondClusters, double maskRadius,
                                    double maxRelativeError)
    {
        setMaxError(maxError);
        setMaxRelativeError(maxRelativeError);
        setMinEigenGap(minEigenGap);
        setMaxSecondClusters(maxSecondClusters);
        setMaskRadius(maskRadius);
    }

    TwoPlaneResult evaluate(const Matx33d& H1, const Matx33d& H2, InputArray points1, InputArray points2,
                            Size trainSize) const CV_OVERRIDE
    {
        std::vector<Point2d> p1, p2;
        toPoints(points1, p1);
        toPoints(points2, p2);
        CV_CheckEQ(p1.size(), p2.size(), "points1 and points2 must have the same length");
        if (p1.empty() && hasArea(trainSize))
            viewGridPoints(H1, H2, trainSize, p1, p2);
        return evaluatePoints(H1, H2, p1, p2);
    }

    TwoPlaneResult verify(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                          const std::vector<DMatch>& matches, const Verification& first,
                          const std::vector<std::vector<int> >& candidates, const Ptr<HomographyHoughVerifier>& verifier,
                          Size trainSize, Size querySize) const CV_OVERRIDE
    {
        CV_Assert(verifier);
        TwoPlaneResult best;
        best.H1 = first.transform;
        best.flags = TWO_PLANE_NO_SECOND;
        if (!secondPlaneSearch_ || first.inliers.empty())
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
        const NearPoints near1(in1, maskRadius_), near2(in2, maskRadius_);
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
            if (tried >= maxSecondClusters_)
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
                                              first, in1, in2, verifier, trainSize, querySize, best);
            best.secondSeeds = (int)verifiedSeeds.size();
            if (consistent)
                return best;
        }
        // Beyond the Hough bins: the dominant plane of what is left of the view's matches.
        std::vector<int> seed;
        Matx33d seedH;
        if (robustSecondSeed_ && robustSeed(queryKeypoints, trainKeypoints, pool, seed, seedH) &&
            std::find(verifiedSeeds.begin(), verifiedSeeds.end(), seed) == verifiedSeeds.end())
        {
            trySecond(queryKeypoints, trainKeypoints, pool, toGlobal, seed, seedH, first, in1, in2, verifier,
                      trainSize, querySize, best);
            best.secondSeeds = (int)verifiedSeeds.size() + 1;
        }
        return best;
    }

    bool computePose(TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2, InputArray points1,
                     InputArray points2) const CV_OVERRIDE
    {
        result.hasPose = false;
        if (norm(result.F) == 0 || !isFinite(result.F) || !isFinite(K1) || !isFinite(K2))
            return false;
        if (!(std::abs(determinant(K1)) > 1e-12) || !(std::abs(determinant(K2)) > 1e-12))
            CV_Error(Error::StsBadArg, "computePose: intrinsics must be invertible");
        std::vector<Point2d> p1, p2;
        toPoints(points1, p1);
        toPoints(points2, p2);
        CV_CheckEQ(p1.size(), p2.size(), "points1 and points2 must have the same length");
        if (p1.size() < 5)
            return false;
        const Matx33d K1i = K1.inv(), K2i = K2.inv();
        std::vector<Point2d> n1(p1.size()), n2(p2.size());
        for (size_t i = 0; i < p1.size(); i++)
        {
            project(K1i, p1[i], n1[i]);
            project(K2i, p2[i], n2[i]);
        }
        Matx33d E = unitFrobenius(K2.t() * result.F * K1);
        // Project onto the essential manifold (two equal singular values, one zero).
        Matx33d U, Vt;
        Vec3d w;
        SVD::compute(E, w, U, Vt);
        E = U * Matx33d::diag(Vec3d(1, 1, 0)) * Vt;
        // Which of E's four decompositions has the points in front of both cameras, by the
        // vote of an even sample of the points: recoverPose triangulates every point four
        // times (strecha-dev fountain-P11 1-2, 1231 points: 70 M instructions a call, 22 M
        // with the sample). R and t are E's whatever the sample; only a near tie between two
        // decompositions, a degenerate E, could go the other way (on the real sets the
        // sample picked what all the points picked, every time).
        std::vector<Point2d> s1, s2;
        const size_t stride = (n1.size() + kPoseVotePoints - 1) / kPoseVotePoints;
        for (size_t i = 0; i < n1.size(); i += stride)
        {
            s1.push_back(n1[i]);
            s2.push_back(n2[i]);
        }
        Mat R, t;
        const int good = recoverPose(Mat(E), s1, s2, R, t, 1.0, Point2d(0, 0));
        if (good < 5)
            return false;
        result.E = E;
        result.R = Matx33d(R);
        result.t = Vec3d(t);
        if (poseRefinement_ != POSE_REFINE_NONE && refinePose(p1, p2, K1, K2, result.R, result.t))
            adoptPose(result, K1, K2, p1, p2);
        // H_c = K2^-1 H K1 ~ R + t m^T with m = n / d: solve lambda H_c - t m^T = R in least squares.
        for (int k = 0; k < 2; k++)
        {
            const Matx33d Hc = K2i * (k == 0 ? result.H1 : result.H2) * K1;
            Matx<double, 9, 4> A;
            Vec<double, 9> b;
            for (int i = 0; i < 3; i++)
                for (int j = 0; j < 3; j++)
                {
                    const int row = 3 * i + j;
                    A(row, 0) = Hc(i, j);
                    for (int c = 0; c < 3; c++)
                        A(row, 1 + c) = c == j ? -result.t[i] : 0.;
                    b[row] = result.R(i, j);
                }
            Vec4d x;
            solve(A, b, x, DECOMP_SVD);
            const Vec3d m(x[1], x[2], x[3]);
            const double inv = norm(m);
            (k == 0 ? result.normal1 : result.normal2) = inv > 0 ? m * (1. / inv) : m;
            (k == 0 ? result.inverseDistance1 : result.inverseDistance2) = inv;
        }
        result.hasPose = true;
        return true;
    }

    int getPoseRefinement() const CV_OVERRIDE { return poseRefinement_; }
    void setPoseRefinement(int method) CV_OVERRIDE
    {
        CV_Check(method, method >= POSE_REFINE_NONE && method <= POSE_REFINE_OPENGV,
                 "poseRefinement must be POSE_REFINE_NONE, POSE_REFINE_CERES or POSE_REFINE_OPENGV");
        if (!isPoseRefinementAvailable(method))
            CV_Error(Error::StsNotImplemented, method == POSE_REFINE_CERES
                                                   ? "recog3d was built without Ceres (POSE_REFINE_CERES)"
                                                   : "recog3d was built without OpenGV (POSE_REFINE_OPENGV)");
        poseRefinement_ = method;
    }

    double getMaxError() const CV_OVERRIDE { return maxError_; }
    void setMaxError(double e) CV_OVERRIDE
    {
        CV_Check(e, e > 0, "maxError must be positive");
        maxError_ = e;
    }
    bool getSecondPlaneSearch() const CV_OVERRIDE { return secondPlaneSearch_; }
    void setSecondPlaneSearch(bool on) CV_OVERRIDE { secondPlaneSearch_ = on; }
    bool getRobustSecondSeed() const CV_OVERRIDE { return robustSecondSeed_; }
    void setRobustSecondSeed(bool on) CV_OVERRIDE { robustSecondSeed_ = on; }
    double getMaxRelativeError() const CV_OVERRIDE { return maxRelativeError_; }
    void setMaxRelativeError(double e) CV_OVERRIDE
    {
        CV_Check(e, e > 0, "maxRelativeError must be positive");
        maxRelativeError_ = e;
    }
    double getMinEigenGap() const CV_OVERRIDE { return minEigenGap_; }
    void setMinEigenGap(double g) CV_OVERRIDE
    {
        CV_Check(g, g >= 0, "minEigenGap must be >= 0");
        minEigenGap_ = g;
    }
    int getMaxSecondClusters() const CV_OVERRIDE { return maxSecondClusters_; }
    void setMaxSecondClusters(int n) CV_OVERRIDE
    {
        CV_CheckGE(n, 0, "maxSecondClusters must be >= 0");
        maxSecondClusters_ = n;
    }
    double getMaskRadius() const CV_OVERRIDE { return maskRadius_; }
    void setMaskRadius(double px) CV_OVERRIDE
    {
        CV_Check(px, px >= 0, "maskRadius must be >= 0");
        maskRadius_ = px;
    }

    void write(FileStorage& fs) const CV_OVERRIDE
    {
        writeFormatHeader(fs, getDefaultName(), kFormatVersion);
        fs << "secondPlaneSearch" << (int)secondPlaneSearch_ << "maxError" << maxError_ << "maxRelativeError"
           << maxRelativeError_ << "robustSecondSeed"
           << (int)robustSecondSeed_ << "minEigenGap" << minEigenGap_ << "maxSecondClusters" << maxSecondClusters_
           << "maskRadius" << maskRadius_ << "poseRefinement" << poseRefinement_;
    }

    //! The strong guarantee: read into a copy, taken only when every value is valid.
    void read(const FileNode& fn) CV_OVERRIDE { readAtomically(*this, fn); }
    //! read() without the guarantee: assigns as it goes.
    void readParameters(const FileNode& fn)
    {
        checkFormatHeader(fn, getDefaultName(), kFormatVersion);
        double e = maxError_, re = maxRelativeError_, g = minEigenGap_, r = maskRadius_;
        int n = maxSecondClusters_;
        readOptional(fn, "maxError", e);
        readOptional(fn, "maxRelativeError", re);
        bool robust = robustSecondSeed_, search = secondPlaneSearch_;
        readOptional(fn, "robustSecondSeed", robust);
        readOptional(fn, "secondPlaneSearch", search);
        readOptional(fn, "minEigenGap", g);
        readOptional(fn, "maxSecondClusters", n);
        readOptional(fn, "maskRadius", r);
        int refinement = POSE_REFINE_NONE;
        readOptional(fn, "poseRefinement", refinement);
        setMaxError(e);
        setMaxRelativeError(re);
        setRobustSecondSeed(robust);
        setSecondPlaneSearch(search);
        setMinEigenGap(g);
        setMaxSecondClusters(n);
        setMaskRadius(r);
        if (refinement != POSE_REFINE_NONE && refinement >= 0 && refinement <= POSE_REFINE_OPENGV &&
            !isPoseRefinementAvailable(refinement))
        {
            CV_LOG_WARNING(NULL, "recog3d: the model asks for pose refinement " << refinement
                                 << ", which this build lacks; using POSE_REFINE_NONE");
            refinement = POSE_REFINE_NONE;
        }
        setPoseRefinement(refinement);
    }

private:
    /** Fits H2 from `seed` (indices into the masked pool) and evaluates it with H1. Keeps the
    most informative answer in `best` (consistent, else inconsistent, else no evidence);
    true when the pair is consistent. */
    bool trySecond(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
                   const std::vector<DMatch>& pool, const std::vector<int>& toGlobal, const std::vector<int>& seed,
                   const Matx33d& seedTransform, const Verification& first, const std::vector<Point2d>& in1,
                   const std::vector<Point2d>& in2, const Ptr<HomographyHoughVerifier>& verifier, Size trainSize,
                   Size querySize, TwoPlaneResult& best) const
    {
        const Verification second =
            verifier->verify(queryKeypoints, trainKeypoints, pool, seed, seedTransform, trainSize, querySize);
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
        TwoPlaneResult r = evaluatePoints(first.transform, second.transform, a, b);
        r.inliers2 = inliers2;
        const bool consistent = r.decision == TWO_PLANE_CONSISTENT;
        // An inconsistent pair beats "no evidence"; a consistent one beats both.
        if (consistent || best.decision == TWO_PLANE_NO_3D_EVIDENCE)
            best = r;
        return consistent;
    }

    /** USAC on the masked pool's finite matches: the inliers of the dominant remaining
    plane as a seed (indices into the pool) and its homography; false when too few are left. */
    static bool robustSeed(const std::vector<KeyPoint>& queryKeypoints, const std::vector<KeyPoint>& trainKeypoints,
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

    bool refinePose(const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, const Matx33d& K1,
                    const Matx33d& K2, Matx33d& R, Vec3d& t) const
    {
#ifdef HAVE_CERES
        if (poseRefinement_ == POSE_REFINE_CERES)
            return refinePoseCeres(p1, p2, K1, K2, kRefineScalePx, R, t);
#endif
#ifdef HAVE_OPENGV
        if (poseRefinement_ == POSE_REFINE_OPENGV)
            return refinePoseOpenGV(p1, p2, K1, K2, kRefineScalePx, R, t);
#endif
        CV_UNUSED(p1); CV_UNUSED(p2); CV_UNUSED(K1); CV_UNUSED(K2); CV_UNUSED(R); CV_UNUSED(t);
        return false;
    }

    //! E, F, epipoles and the Sampson error of the points from a refined result.R, result.t.
    static void adoptPose(TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2,
                          const std::vector<Point2d>& p1, const std::vector<Point2d>& p2)
    {
        result.E = unitFrobenius(skew(result.t) * result.R);
        result.F = canonicalSign(unitFrobenius(fundamentalFromPose(result.R, result.t, K1, K2)));
        const Vec3d e1 = K1 * (-(result.R.t() * result.t)), e2 = K2 * result.t;
        result.epipole1 = e1 * (1. / norm(e1));
        result.epipole2 = e2 * (1. / norm(e2));
        std::vector<double> s(p1.size());
        for (size_t i = 0; i < p1.size(); i++)
            s[i] = sampson(result.F, p1[i], p2[i]);
        std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
        result.sampsonError = s[s.size() / 2];
    }

    TwoPlaneResult evaluatePoints(const Matx33d& H1, const Matx33d& H2, const std::vector<Point2d>& p1,
                                  const std::vector<Point2d>& p2) const
    {
        TwoPlaneResult res;
        res.H1 = H1;
        res.H2 = H2;
        if (!isFinite(H1) || !isFinite(H2))
        {
            res.flags |= TWO_PLANE_NONFINITE;
            return res;
        }
        for (size_t i = 0; i < p1.size(); i++)
            if (!std::isfinite(p1[i].x) || !std::isfinite(p1[i].y) || !std::isfinite(p2[i].x) || !std::isfinite(p2[i].y))
            {
                res.flags |= TWO_PLANE_NONFINITE;
                return res;
            }
        const Matx33d T1 = hartleyTransform(p1.data(), (int)p1.size());
        const Matx33d T2 = hartleyTransform(p2.data(), (int)p2.size());
        Matx33d A1 = T2 * H1 * T1.inv(), A2 = T2 * H2 * T1.inv();
        if (!unitDeterminant(A1) || !unitDeterminant(A2))
        {
            res.flags |= TWO_PLANE_SINGULAR;
            return res;
        }
        const Matx33d G = A2.inv() * A1;
        // A re-discovered plane: G close to a multiple of the identity.
        const double tg = trace(G) / 3.;
        res.parallax = std::abs(tg) > 0 ? norm(G - tg * Matx33d::eye()) / std::abs(tg) : 0.;
        if (!(res.parallax >= minEigenGap_))
        {
            res.flags |= TWO_PLANE_SAME_PLANE;
            return res;
        }
        Complex lambda[3];
        eigenvalues3(G, lambda);
        int k = -1;
        double gap = -1;
        for (int i = 0; i < 3; i++)
        {
            if (std::abs(lambda[i].imag()) > 1e-12 * std::abs(lambda[i]))
                continue;  // the single eigenvalue is real; a complex pair is the split double one
            const Complex others = (lambda[(i + 1) % 3] + lambda[(i + 2) % 3]) * 0.5;
            const double d = std::abs(lambda[i] - others);
            if (d > gap)
            {
                gap = d;
                k = i;
            }
        }
        double scale = 0;
        for (int i = 0; i < 3; i++)
            scale = std::max(scale, std::abs(lambda[i]));
        res.eigenGap = k >= 0 && scale > 0 ? gap / scale : 0.;
        if (k < 0 || res.eigenGap < minEigenGap_)
        {
            res.flags |= TWO_PLANE_SMALL_EIGEN_GAP;
            return res;
        }
        const Vec3d e = nullVector(G, lambda[k].real());
        if (norm(e) == 0)
        {
            res.flags |= TWO_PLANE_SMALL_EIGEN_GAP;
            return res;
        }
        // Eq. 5: F1 from H2, F2 from H1; Eq. 7 tests each H against the other's F.
        const Matx33d F1 = unitFrobenius(skew(A2 * e) * A2);
        const Matx33d F2 = unitFrobenius(skew(A1 * e) * A1);
        res.consistencyError = std::max(symmetricPartNorm(A1, F1), symmetricPartNorm(A2, F2));
        res.relativeError = res.consistencyError / res.parallax;

        const Matx33d Fn = unitFrobenius(F1 + (F1.dot(F2) >= 0 ? F2 : -F2));
        res.F = canonicalSign(unitFrobenius(T2.t() * Fn * T1));
        Vec3d e1 = T1.inv() * e, e2 = T2.inv() * (A1 * e);
        res.epipole1 = e1 * (1. / norm(e1));
        res.epipole2 = e2 * (1. / norm(e2));
        if (!p1.empty())
        {
            std::vector<double> s(p1.size());
            for (size_t i = 0; i < p1.size(); i++)
                s[i] = sampson(res.F, p1[i], p2[i]);
            std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
            res.sampsonError = s[s.size() / 2];
            for (size_t i = 0; i < p1.size(); i++)
            {
                Point2d a, b;
                s[i] = project(H1, p1[i], a) && project(H2, p1[i], b) ? norm(a - b) : 0.;
            }
            std::nth_element(s.begin(), s.begin() + s.size() / 2, s.end());
            res.parallaxPx = s[s.size() / 2];
        }
        res.decision = res.consistencyError <= maxError_ && res.relativeError <= maxRelativeError_ ? TWO_PLANE_CONSISTENT
                                                                                                  : TWO_PLANE_INCONSISTENT;
        return res;
    }

    // maxRelativeError 0.3: the 10th percentile of structureless near-identity pairs (0.29-0.35
    // at every parallax); the true pairs of real scenes reach 0.24 (doc/notes.md).
    double maxError_ = 0.03, maxRelativeError_ = 0.3, minEigenGap_ = 0.02;
    int maxSecondClusters_ = 10;
    double maskRadius_ = 4.;
    int poseRefinement_ = POSE_REFINE_NONE;
    bool robustSecondSeed_ = true;
    bool secondPlaneSearch_ = true;
};

} // namespace

bool TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(int method)
{
    switch (method)
    {
    case POSE_REFINE_NONE:
        return true;
#ifdef HAVE_CERES
    case POSE_REFINE_CERES:
        return true;
#endif
#ifdef HAVE_OPENGV
    case POSE_REFINE_OPENGV:
        return true;
#endif
    default:
        return false;
    }
}

Ptr<TwoPlaneEpipolarConsistency> TwoPlaneEpipolarConsistency::create(double maxError, double minEigenGap,
                                                                     int maxSecondClusters, double maskRadius,
                                                                     double maxRelativeError)
{
    return makePtr<TwoPlaneEpipolarConsistencyImpl>(maxError, minEigenGap, maxSecondClusters, maskRadius,
                                                    maxRelativeError);
}

} // namespace cv
