// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Ceres backend: R (unit quaternion) and t (unit sphere) minimising the Sampson
// error in pixels of F = K2^-T [t]x R K1^-1 under a Cauchy loss.
#include "precomp.hpp"
#include "geometry.hpp"
#include "pose_refinement.hpp"

#ifdef HAVE_CERES
#include <ceres/ceres.h>
#include <ceres/rotation.h>

namespace cv {
namespace recog3d {
namespace {

struct SampsonResidual
{
    // n1, n2: K^-1 x (normalised camera coordinates); A1 = K1^-T, A2 = K2^-T.
    SampsonResidual(const Vec3d& n1, const Vec3d& n2, const Matx33d& A1, const Matx33d& A2)
        : n1_(n1), n2_(n2), A1_(A1), A2_(A2)
    {
    }

    template <typename T> bool operator()(const T* q, const T* t, T* residual) const
    {
        T R[9];
        ceres::QuaternionToRotation(q, R);  // row-major
        // E = [t]x R
        const T tx[9] = { T(0), -t[2], t[1], t[2], T(0), -t[0], -t[1], t[0], T(0) };
        T E[9];
        for (int i = 0; i < 3; i++)
            for (int j = 0; j < 3; j++)
                E[3 * i + j] = tx[3 * i] * R[j] + tx[3 * i + 1] * R[3 + j] + tx[3 * i + 2] * R[6 + j];
        T En1[3], Etn2[3];
        for (int i = 0; i < 3; i++)
        {
            En1[i] = E[3 * i] * n1_[0] + E[3 * i + 1] * n1_[1] + E[3 * i + 2] * n1_[2];
            Etn2[i] = E[i] * n2_[0] + E[3 + i] * n2_[1] + E[6 + i] * n2_[2];
        }
        // x2^T F x1 = n2^T E n1; F x1 = K2^-T E n1; F^T x2 = K1^-T E^T n2 (first two rows).
        const T num = n2_[0] * En1[0] + n2_[1] * En1[1] + n2_[2] * En1[2];
        T den = T(0);
        for (int r = 0; r < 2; r++)
        {
            const T a = A2_(r, 0) * En1[0] + A2_(r, 1) * En1[1] + A2_(r, 2) * En1[2];
            const T b = A1_(r, 0) * Etn2[0] + A1_(r, 1) * Etn2[1] + A1_(r, 2) * Etn2[2];
            den += a * a + b * b;
        }
        residual[0] = num / sqrt(den + T(1e-300));
        return true;
    }

    Vec3d n1_, n2_;
    Matx33d A1_, A2_;
};

} // namespace

bool refinePoseCeres(const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, const Matx33d& K1,
                     const Matx33d& K2, double lossScale, Matx33d& R, Vec3d& t)
{
    CV_Assert(p1.size() == p2.size() && p1.size() >= 5 && lossScale > 0);
    Vec3d rvec;
    Rodrigues(R, rvec);
    double q[4], tv[3] = { t[0], t[1], t[2] };
    ceres::AngleAxisToQuaternion(rvec.val, q);
    const double tn = std::sqrt(tv[0] * tv[0] + tv[1] * tv[1] + tv[2] * tv[2]);
    if (!(tn > 0))
        return false;
    for (double& v : tv)
        v /= tn;

    const Matx33d K1i = K1.inv(), K2i = K2.inv();
    const Matx33d A1 = K1i.t(), A2 = K2i.t();
    ceres::Problem problem;
    for (size_t i = 0; i < p1.size(); i++)
    {
        const Vec3d n1 = K1i * Vec3d(p1[i].x, p1[i].y, 1.), n2 = K2i * Vec3d(p2[i].x, p2[i].y, 1.);
        problem.AddResidualBlock(new ceres::AutoDiffCostFunction<SampsonResidual, 1, 4, 3>(
                                     new SampsonResidual(n1, n2, A1, A2)),
                                 new ceres::CauchyLoss(lossScale), q, tv);
    }
    problem.SetManifold(q, new ceres::QuaternionManifold());
    problem.SetManifold(tv, new ceres::SphereManifold<3>());

    ceres::Solver::Options options;
    options.linear_solver_type = ceres::DENSE_QR;
    options.max_num_iterations = 50;
    options.num_threads = 1;
    options.logging_type = ceres::SILENT;
    options.minimizer_progress_to_stdout = false;
    ceres::Solver::Summary summary;
    ceres::Solve(options, &problem, &summary);
    if (!summary.IsSolutionUsable())
        return false;

    double Rm[9];
    ceres::QuaternionToRotation(q, Rm);
    const Matx33d Rr(Rm);
    const Vec3d tr(tv[0], tv[1], tv[2]);
    if (!isFinite(Rr) || !isFinite(tr[0]) || !isFinite(tr[1]) || !isFinite(tr[2]) || !(norm(tr) > 0))
        return false;
    R = Rr;
    t = tr * (1. / norm(tr));
    return true;
}

} // namespace recog3d
} // namespace cv

#endif // HAVE_CERES
