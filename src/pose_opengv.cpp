// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// OpenGV backend: relative_pose::optimize_nonlinear on bearing vectors. OpenGV's
// pose is viewpoint 2 seen from viewpoint 1 (X1 = R12 X2 + t12), so R12 = R^T and
// t12 = -R^T t for our X2 = R X1 + t. Its optimiser has no robust loss: the points
// are gated by their Sampson error under the current pose (two passes).
#include "precomp.hpp"
#include "geometry.hpp"
#include "pose_refinement.hpp"

#ifdef HAVE_OPENGV
#include <opengv/relative_pose/CentralRelativeAdapter.hpp>
#include <opengv/relative_pose/methods.hpp>

namespace cv {
namespace recog3d {
namespace {

opengv::bearingVector_t bearing(const Matx33d& Ki, const Point2d& p)
{
    const Vec3d v = Ki * Vec3d(p.x, p.y, 1.);
    return opengv::bearingVector_t(v[0], v[1], v[2]).normalized();
}

} // namespace

bool refinePoseOpenGV(const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, const Matx33d& K1,
                      const Matx33d& K2, double gate, Matx33d& R, Vec3d& t)
{
    CV_Assert(p1.size() == p2.size() && p1.size() >= 5 && gate > 0);
    const Matx33d K1i = K1.inv(), K2i = K2.inv();
    Matx33d Rc = R;
    Vec3d tc = t;
    for (int pass = 0; pass < 2; pass++)
    {
        const Matx33d F = fundamentalFromPose(Rc, tc, K1, K2);
        std::vector<double> err(p1.size());
        for (size_t i = 0; i < p1.size(); i++)
            err[i] = sampson(F, p1[i], p2[i]);
        std::vector<double> sorted(err);
        std::nth_element(sorted.begin(), sorted.begin() + sorted.size() / 2, sorted.end());
        // A poor start spreads every error: gate at three medians, never below `gate`.
        const double threshold = std::max(gate, 3. * sorted[sorted.size() / 2]);
        opengv::bearingVectors_t f1, f2;
        for (size_t i = 0; i < p1.size(); i++)
            if (err[i] <= threshold)
            {
                f1.push_back(bearing(K1i, p1[i]));
                f2.push_back(bearing(K2i, p2[i]));
            }
        if (f1.size() < 5)
            return false;
        opengv::rotation_t R12;
        opengv::translation_t t12;
        const Matx33d Rt = Rc.t();
        const Vec3d c = -(Rt * tc);
        for (int i = 0; i < 3; i++)
        {
            t12(i) = c[i];
            for (int j = 0; j < 3; j++)
                R12(i, j) = Rt(i, j);
        }
        opengv::relative_pose::CentralRelativeAdapter adapter(f1, f2, t12, R12);
        const opengv::transformation_t T = opengv::relative_pose::optimize_nonlinear(adapter);
        if (!T.allFinite())
            return false;
        Matx33d R12r;
        Vec3d t12r;
        for (int i = 0; i < 3; i++)
        {
            t12r[i] = T(i, 3);
            for (int j = 0; j < 3; j++)
                R12r(i, j) = T(i, j);
        }
        const Vec3d tn = -(R12r.t() * t12r);
        if (!(norm(tn) > 0))
            return false;
        Rc = R12r.t();
        tc = tn * (1. / norm(tn));
    }
    R = Rc;
    t = tc;
    return true;
}

} // namespace recog3d
} // namespace cv

#endif // HAVE_OPENGV
