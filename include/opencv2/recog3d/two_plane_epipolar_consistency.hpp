// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_TWO_PLANE_EPIPOLAR_CONSISTENCY_HPP
#define OPENCV_RECOG3D_TWO_PLANE_EPIPOLAR_CONSISTENCY_HPP

#include "opencv2/core.hpp"
#include "opencv2/features2d.hpp"
#include "opencv2/recog3d/verification.hpp"
#include "opencv2/recog3d/homography_hough_verifier.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

//! Outcome of the two-plane check.
enum TwoPlaneDecision
{
    TWO_PLANE_NO_3D_EVIDENCE = 0, //!< no valid, distinct, well-conditioned second homography
    TWO_PLANE_CONSISTENT = 1,     //!< both homographies are induced by one epipolar geometry
    TWO_PLANE_INCONSISTENT = 2    //!< the homographies contradict each other
};

//! Why a pair gave no 3D evidence (bits of TwoPlaneResult::flags).
enum TwoPlaneFlags
{
    TWO_PLANE_NONFINITE = 1,      //!< a matrix had NaN or Inf entries
    TWO_PLANE_SINGULAR = 2,       //!< H1 or H2 is (nearly) singular
    TWO_PLANE_SAME_PLANE = 4,     //!< H2^-1 H1 is close to a multiple of the identity
    TWO_PLANE_SMALL_EIGEN_GAP = 8,//!< no eigenvalue of H2^-1 H1 stands apart from the other two
    TWO_PLANE_NO_SECOND = 16      //!< no second homography was found (verify() only)
};

/** @brief Refinement of the relative pose after the closed form of computePose().

The optional backends exist only when recog3d was built with the library (CMake
options RECOG3D_WITH_CERES, RECOG3D_WITH_OPENGV, on by default, used when the
Debian packages libceres-dev / libopengv-dev are found); ask
TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(). Both refine R and t on the
points given to computePose() (the recognizer gives the inliers of both planes),
and then E, F, the epipoles and the plane parameters are recomputed from the
refined pose. */
enum PoseRefinement
{
    POSE_REFINE_NONE = 0,  //!< closed form only: E = K2^T F K1 of the two-plane F, cv::recoverPose
    POSE_REFINE_CERES = 1, //!< Ceres: Sampson error in pixels, Cauchy loss of scale 1 px, R and t on their manifolds
    POSE_REFINE_OPENGV = 2 //!< OpenGV: relative_pose::optimize_nonlinear on the bearing vectors, gated by Sampson error
};

/** @brief Two homographies, the epipolar geometry they imply, and its 3D pose.

Matrices map training-view (image 1) points to query (image 2) points.
`consistencyError` is Eq. 7 of @cite Recog3D computed in Hartley-normalised
coordinates with det H = 1 and ||F||_F = 1; `sampsonError` is the median Sampson
distance in pixels of the point pairs given to evaluate() against F.
*/
struct CV_EXPORTS_W_SIMPLE TwoPlaneResult
{
    CV_WRAP TwoPlaneResult() : decision(TWO_PLANE_NO_3D_EVIDENCE), flags(0), consistencyError(-1.), parallax(0.),
        relativeError(-1.), parallaxPx(-1.), sampsonError(-1.), eigenGap(0.), H1(Matx33d::eye()), H2(Matx33d::eye()),
        F(Matx33d::zeros()), secondSeeds(0), hasPose(false), E(Matx33d::zeros()), R(Matx33d::eye()),
        inverseDistance1(0.), inverseDistance2(0.) {}

    CV_PROP_RW int decision;            //!< a TwoPlaneDecision
    CV_PROP_RW int flags;               //!< TwoPlaneFlags bits
    CV_PROP_RW double consistencyError; //!< Eq. 7, dimensionless; -1 when not computed
    /** How far the planes are apart: ||G / (tr G / 3) - I||_F for G = H2^-1 H1 (normalised, det 1).
    0 for one plane; Eq. 7 of any pair of homographies shrinks with it. */
    CV_PROP_RW double parallax;
    //! consistencyError / parallax: the scale-free error the decision uses; -1 when not computed
    CV_PROP_RW double relativeError;
    //! median over the points of |H1 x - H2 x| (query px); -1 without points or trainSize
    CV_PROP_RW double parallaxPx;
    //! median Sampson error (px) of the points against F; -1 without points or trainSize
    CV_PROP_RW double sampsonError;
    CV_PROP_RW double eigenGap;         //!< distance of the chosen eigenvalue from the other two, relative
    CV_PROP_RW Matx33d H1;              //!< first homography (query = H1 * train)
    CV_PROP_RW Matx33d H2;              //!< second homography, from another Hough bin
    CV_PROP_RW Matx33d F;               //!< x2^T F x1 = 0, pixels, ||F||_F = 1
    CV_PROP_RW Vec3d epipole1;          //!< epipole in the training view (F e1 = 0), unit norm
    CV_PROP_RW Vec3d epipole2;          //!< epipole in the query (F^T e2 = 0), unit norm
    CV_PROP_RW std::vector<int> inliers2; //!< verify(): inliers of H2, indices into the match pool
    CV_PROP_RW int secondSeeds;         //!< verify(): H2 seeds fitted (candidate clusters, robust seed)

    CV_PROP_RW bool hasPose;            //!< true after a successful computePose()
    CV_PROP_RW Matx33d E;               //!< essential matrix K2^T F K1
    CV_PROP_RW Matx33d R;               //!< rotation of the query camera relative to the view camera
    CV_PROP_RW Vec3d t;                 //!< unit translation direction, X2 = R X1 + t
    CV_PROP_RW Vec3d normal1;           //!< unit normal of plane 1 in view-camera coordinates
    CV_PROP_RW Vec3d normal2;           //!< unit normal of plane 2
    CV_PROP_RW double inverseDistance1; //!< 1/d of plane 1, in units of |t|
    CV_PROP_RW double inverseDistance2; //!< 1/d of plane 2
};

/** @brief The 3D constraint of @cite Recog3D (3.2.2): two homographies from different
Hough bins must be induced by one epipolar geometry.

With e the non-degenerate eigenvector of H2^-1 H1 (the epipole in image 1; the
other two eigenvalues are equal for an exact pair of plane homographies),
F1 = [H2 e]x H2 and F2 = [H1 e]x H1 (Eq. 4-5; F = [e']x H for any plane homography H,
@cite HartleyZisserman04), and the self-consistency error is
(Eq. 6-7) e = max(|H1^T F1 + F1^T H1|, |H2^T F2 + F2^T H2|) (Frobenius norms).
Each homography is tested against the F built from the *other* one: H^T [v]x H is
skew-symmetric for any H and v, so testing H against its own F would always give 0.

A pair is TWO_PLANE_CONSISTENT when both `consistencyError` <= `maxError` and
`relativeError` <= `maxRelativeError`. Eq. 7 of *any* two homographies shrinks with their
parallax (the distance of G = H2^-1 H1 from a multiple of the identity), so near-identity pairs
would pass `maxError` whatever their geometry; `relativeError`, Eq. 7 over that parallax, is
scale-free and rejects them. Both are computed in Hartley-normalised coordinates of the given
points (or of a grid over the view, see evaluate()). Pairs that are nearly the same plane, with
singular matrices or with an eigen-gap below `minEigenGap` give TWO_PLANE_NO_3D_EVIDENCE: they
neither accept nor reject. `sampsonError` and `parallaxPx` are reported, not used: a small Eq. 7
error does not guarantee an accurate F away from the two planes.
*/
class CV_EXPORTS_W TwoPlaneEpipolarConsistency : public Algorithm
{
public:
    /** @param maxError largest Eq. 7 error (dimensionless, normalised coordinates) of a consistent pair, > 0.
    @param minEigenGap relative eigen-gap of G (and its distance from a multiple of the identity)
           below which the pair gives no 3D evidence, >= 0.
    @param maxSecondClusters how many further clusters verify() tries for H2, >= 0. An object votes
           into up to 16 bins, and many of the next ones re-find H1. 0 tries none; with the robust
           second seed off too (setRobustSecondSeed()), verify() searches nothing and the
           recognizer skips the search (see setMaxSecondClusters()).
    @param maskRadius radius (px) masked around every H1 inlier, in both images, before fitting H2, >= 0.
    @param maxRelativeError largest Eq. 7 error over the parallax (`relativeError`) of a consistent pair, > 0.
    Every setter throws (cv::Exception) on a value out of its range. */
    CV_WRAP static Ptr<TwoPlaneEpipolarConsistency> create(double maxError = 0.03, double minEigenGap = 0.02,
                                                           int maxSecondClusters = 10, double maskRadius = 4.,
                                                           double maxRelativeError = 0.3);

    /** @brief Evaluates Eq. 4-7 for a homography pair.
    @param H1 first homography (query = H1 * train).
    @param H2 second homography.
    @param points1 optional training-view points (Nx2, CV_32F/CV_64F or vector<Point2f>), used for
           Hartley normalisation and the Sampson error.
    @param points2 the matching query points.
    @param trainSize without points: the size of the training view, whose 3 x 3 grid of points
           (mapped by H1 and by H2 for the query) stands in for them, so that the errors are
           normalised as with points. Without points and size the coordinates are used as given.
    @return the result; bad matrices give TWO_PLANE_NO_3D_EVIDENCE with their flags. Throws
    when the point arrays differ in length or are not Nx2 floating point. */
    CV_WRAP virtual TwoPlaneResult evaluate(const Matx33d& H1, const Matx33d& H2, InputArray points1 = noArray(),
                                            InputArray points2 = noArray(), Size trainSize = Size()) const = 0;

    /** @brief The strict check of the recognizer: finds H2 among further clusters and evaluates the pair.
    The matches near H1's inliers are masked (getMaskRadius()); then up to getMaxSecondClusters()
    candidates seed H2 in turn, and the first consistent pair is returned. When none is, and
    getRobustSecondSeed() is on, the dominant plane of the remaining matches (cv::findHomography
    with USAC_FAST, 3 px, on at least 12 of them) seeds one more H2. Without a consistent pair
    the result is the first inconsistent one, else TWO_PLANE_NO_3D_EVIDENCE with
    TWO_PLANE_NO_SECOND.
    @param queryKeypoints query keypoints.
    @param trainKeypoints keypoints of the view.
    @param matches the match pool of this view.
    @param first the verification that produced H1 (its inliers are masked).
    @param candidates further clusters of this view in vote order, each as indices into `matches`.
    @param verifier fits H2 (the same machinery as H1).
    @param trainSize size of the view image.
    @param querySize size of the query image. */
    CV_WRAP virtual TwoPlaneResult verify(const std::vector<KeyPoint>& queryKeypoints,
                                          const std::vector<KeyPoint>& trainKeypoints,
                                          const std::vector<DMatch>& matches, const Verification& first,
                                          const std::vector<std::vector<int> >& candidates,
                                          const Ptr<HomographyHoughVerifier>& verifier, Size trainSize,
                                          Size querySize) const = 0;

    /** @brief Relative pose from F and intrinsics: E, R, t (cheirality-checked on the points with
    cv::recoverPose), and both plane normals and inverse distances.
    With a pose refinement set (setPoseRefinement()), R and t are then refined on the
    points, and E, F, the epipoles and sampsonError follow the refined pose; when the
    backend fails the closed-form pose is kept.
    @return false (result unchanged but hasPose = false) when the pose cannot be recovered. */
    CV_WRAP virtual bool computePose(CV_IN_OUT TwoPlaneResult& result, const Matx33d& K1, const Matx33d& K2,
                                     InputArray points1, InputArray points2) const = 0;

    //! The Eq. 7 error below which a pair is consistent (dimensionless, default: create()).
    CV_WRAP virtual double getMaxError() const = 0;
    //! Sets the Eq. 7 acceptance threshold (> 0).
    CV_WRAP virtual void setMaxError(double maxError) = 0;
    /** @brief Whether verify() searches for a second plane at all (default true).
    Off, verify() returns TWO_PLANE_NO_3D_EVIDENCE with TWO_PLANE_NO_SECOND at once, so
    RECOG3D_COMBINED and RECOG3D_HOMOGRAPHY_3D are strict only where H1 alone is accepted, and no
    detection has 3D evidence or a pose. Stored with the model. doc/results.md measures what the
    search costs and what it adds on each dev set; where 3D evidence decides, it is lost. */
    CV_WRAP virtual bool getSecondPlaneSearch() const = 0;
    //! Turns the second-plane search on or off; see getSecondPlaneSearch().
    CV_WRAP virtual void setSecondPlaneSearch(bool on) = 0;
    //! Whether verify() seeds a last H2 from a robust fit of the matches left after masking (default true).
    CV_WRAP virtual bool getRobustSecondSeed() const = 0;
    //! Turns the robust second seed of verify() on or off.
    CV_WRAP virtual void setRobustSecondSeed(bool on) = 0;
    //! The largest `relativeError` (Eq. 7 over the parallax) of a consistent pair (default: create()).
    CV_WRAP virtual double getMaxRelativeError() const = 0;
    //! Sets the relative-error acceptance threshold (> 0).
    CV_WRAP virtual void setMaxRelativeError(double maxRelativeError) = 0;
    //! Relative eigen-gap of H2^-1 H1 below which the pair gives no 3D evidence (default: create()).
    CV_WRAP virtual double getMinEigenGap() const = 0;
    //! Sets the smallest relative eigen-gap (>= 0).
    CV_WRAP virtual void setMinEigenGap(double gap) = 0;
    //! How many further clusters verify() tries for H2 (default: create()).
    CV_WRAP virtual int getMaxSecondClusters() const = 0;
    /** @brief Sets how many further clusters verify() tries for H2 (>= 0; throws below; 0: only the
    robust seed, when on). To turn the search off, use setSecondPlaneSearch(false). */
    CV_WRAP virtual void setMaxSecondClusters(int n) = 0;
    //! Radius (px) masked around every H1 inlier before H2 is fitted (default: create()).
    CV_WRAP virtual double getMaskRadius() const = 0;
    //! Sets the mask radius around H1 inliers (px, >= 0).
    CV_WRAP virtual void setMaskRadius(double px) = 0;
    //! A PoseRefinement; default POSE_REFINE_NONE.
    CV_WRAP virtual int getPoseRefinement() const = 0;
    /** @brief Selects the pose refinement of computePose().
    Throws (Error::StsNotImplemented) when this build lacks the backend. A model file that asks
    for a missing backend loads with POSE_REFINE_NONE and a warning. */
    CV_WRAP virtual void setPoseRefinement(int method) = 0;
    //! Whether this build of recog3d has the backend (POSE_REFINE_NONE always is).
    CV_WRAP static bool isPoseRefinementAvailable(int method);

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_TwoPlaneEpipolarConsistency"; }
};

//! @}

} // namespace cv

#endif
