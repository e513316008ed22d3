// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The three parts of TwoPlaneEpipolarConsistency (paper 3.2.2), each usable alone: the
// Eq. 4-7 check of two homographies, the search for a second plane, and the relative
// pose. The public class holds their parameters and composes them. Exported for the
// module's tests; not installed.
#ifndef OPENCV_RECOG3D_TWO_PLANE_HPP
#define OPENCV_RECOG3D_TWO_PLANE_HPP

#include "precomp.hpp"

namespace cv {
namespace recog3d {

//! The thresholds of the check (TwoPlaneEpipolarConsistency's maxError, maxRelativeError, minEigenGap).
struct TwoPlaneThresholds
{
    double maxError, maxRelativeError, minEigenGap;
};

/** The Eq. 4-7 check: F from each homography and the epipole of H2^-1 H1, and each
homography tested against the F built from the other. `p1` (view) and `p2` (query), the
points of both planes, set the Hartley normalisation and give the Sampson error and the
parallax in pixels; none: the coordinates as given. Pure: no search, no state. */
CV_EXPORTS TwoPlaneResult checkTwoPlanes(const Matx33d& H1, const Matx33d& H2, const std::vector<Point2d>& p1,
                                         const std::vector<Point2d>& p2, const TwoPlaneThresholds& thresholds);

//! The parameters of the second-plane search (TwoPlaneEpipolarConsistency's of the same names).
struct SecondPlaneSearch
{
    int maxSecondClusters;
    double maskRadius;
    bool robustSecondSeed;
};

/** The search for a second plane: the matches farther than maskRadius from every inlier of
`first` in both images are the pool; the candidate seeds (indices into `matches`), then a
USAC seed on the pool when `robustSecondSeed`, are verified for H2 and checked with H1.
Returns the first consistent pair, else the most informative answer (see
TwoPlaneEpipolarConsistency::verify()). */
CV_EXPORTS TwoPlaneResult searchSecondPlane(const std::vector<KeyPoint>& queryKeypoints,
                                            const std::vector<KeyPoint>& trainKeypoints,
                                            const std::vector<DMatch>& matches,
                                            const Verification& first,
                                            const std::vector<std::vector<int> >& candidates,
                                            const HomographyHoughVerifier& verifier, Size trainSize,
                                            Size querySize, const SecondPlaneSearch& search,
                                            const TwoPlaneThresholds& thresholds);

/** The relative pose from result.F and the intrinsics: E, R, t (closed form, refined by
`refinement`, a PoseRefinement the build has), the planes' normals and inverse distances.
False (result.hasPose false) when F is zero or not finite, or fewer than 5 points. Throws
on singular intrinsics. */
CV_EXPORTS bool computeRelativePose(TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2,
                                    const std::vector<Point2d>& p1, const std::vector<Point2d>& p2, int refinement);

//! The unit-Frobenius-norm F with its entry of largest magnitude positive.
Matx33d canonicalFundamental(const Matx33d& F);
//! The median Sampson error of the pairs under F (pixels); the pairs must not be empty.
double medianSampson(const Matx33d& F, const std::vector<Point2d>& p1, const std::vector<Point2d>& p2);

} // namespace recog3d
} // namespace cv

#endif
