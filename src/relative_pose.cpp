// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The relative pose of the two-plane check: E from F and the intrinsics, its
// decomposition by cheirality, the optional refinement (Ceres, OpenGV) and the planes.
#include "precomp.hpp"
#include "geometry.hpp"
#include "pose_refinement.hpp"
#include "two_plane.hpp"

namespace cv {
namespace recog3d {
namespace {

// Robust scale (Ceres' Cauchy loss) and minimum gate (OpenGV) of the pose refinement, px.
const double kRefineScalePx = 1.;
// computePose() picks E's decomposition by the cheirality vote of at most this many of
// the points (evenly spaced).
const size_t kPoseVotePoints = 256;

bool refinePose(int refinement, const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, const Matx33d& K1,
                const Matx33d& K2, Matx33d& R, Vec3d& t)
{
#ifdef HAVE_CERES
    if (refinement == POSE_REFINE_CERES)
        return refinePoseCeres(p1, p2, K1, K2, kRefineScalePx, R, t);
#endif
#ifdef HAVE_OPENGV
    if (refinement == POSE_REFINE_OPENGV)
        return refinePoseOpenGV(p1, p2, K1, K2, kRefineScalePx, R, t);
#endif
    CV_UNUSED(refinement); CV_UNUSED(p1); CV_UNUSED(p2); CV_UNUSED(K1); CV_UNUSED(K2); CV_UNUSED(R); CV_UNUSED(t);
    return false;
}

//! E, F, epipoles and the Sampson error of the points from a refined result.R, result.t.
void adoptPose(TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2,
               const std::vector<Point2d>& p1, const std::vector<Point2d>& p2)
{
    result.E = unitFrobenius(skew(result.t) * result.R);
    result.F = canonicalFundamental(fundamentalFromPose(result.R, result.t, K1, K2));
    const Vec3d e1 = K1 * (-(result.R.t() * result.t)), e2 = K2 * result.t;
    result.epipole1 = e1 * (1. / norm(e1));
    result.epipole2 = e2 * (1. / norm(e2));
    result.sampsonError = medianSampson(result.F, p1, p2);
}

} // namespace

bool computeRelativePose(TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2,
                         const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, int refinement)
{
    result.hasPose = false;
    if (norm(result.F) == 0 || !isFinite(result.F) || !isFinite(K1) || !isFinite(K2))
        return false;
    if (!(std::abs(determinant(K1)) > 1e-12) || !(std::abs(determinant(K2)) > 1e-12))
        CV_Error(Error::StsBadArg, "computePose: intrinsics must be invertible");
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
    if (refinement != POSE_REFINE_NONE && refinePose(refinement, p1, p2, K1, K2, result.R, result.t))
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

} // namespace recog3d
} // namespace cv
