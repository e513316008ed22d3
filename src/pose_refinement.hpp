// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Optional backends that refine a relative pose after the closed form of the
// two-plane check. Each lives in its own source file and is compiled only when its
// library was found (HAVE_CERES, HAVE_OPENGV); the two-plane check dispatches.
#ifndef OPENCV_RECOG3D_POSE_REFINEMENT_HPP
#define OPENCV_RECOG3D_POSE_REFINEMENT_HPP

#include "precomp.hpp"

namespace cv {
namespace recog3d {

/** Refines R and t (X2 = R X1 + t, |t| = 1, from a cheirality-checked start) on pixel
correspondences p1 (view, intrinsics K1) and p2 (query, K2), at least 5. Each returns false, with
R and t unchanged, when the optimiser fails or gives non-finite values. */
#ifdef HAVE_CERES
//! Ceres: the Sampson error in pixels under a Cauchy loss of scale `lossScale` px.
bool refinePoseCeres(const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, const Matx33d& K1,
                     const Matx33d& K2, double lossScale, Matx33d& R, Vec3d& t);
#endif
#ifdef HAVE_OPENGV
//! OpenGV: relative_pose::optimize_nonlinear, twice, on the bearing vectors of the points
//! whose Sampson error under the current pose is at most max(gate, 3 x median) px.
bool refinePoseOpenGV(const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, const Matx33d& K1,
                      const Matx33d& K2, double gate, Matx33d& R, Vec3d& t);
#endif

} // namespace recog3d
} // namespace cv

#endif
