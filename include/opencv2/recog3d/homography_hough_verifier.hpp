// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_HOMOGRAPHY_HOUGH_VERIFIER_HPP
#define OPENCV_RECOG3D_HOMOGRAPHY_HOUGH_VERIFIER_HPP

#include "opencv2/core.hpp"
#include "opencv2/features2d.hpp"
#include "opencv2/recog3d/verification.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

/** @brief The homography upgrade of a Hough cluster, section 3.2.1 of @cite Recog3D.

The fit starts from a similarity (by default the least-squares similarity of the
cluster's matches; a caller may give any similarity, affinity or homography) and
minimises the damped reprojection error of Eq. 2-3,
@f[ \sum_i \sum_{c \in \{x,y\}} \left(\sigma\, f(e_{ic}/\sigma)\right)^2,\quad
    f(e) = \mathrm{sgn}(e)\ln(1+|e|),\quad e_i = x_{2i} - \pi(H x_{1i}), @f]
with Levenberg-Marquardt in Hartley-normalised coordinates @cite HartleyZisserman04 (a gradient method,
as in the paper, that needs far fewer steps than plain gradient descent).

After each fit the inlier set is collected again from the whole pool: a match is
an inlier when its transfer error is at most `inlierThreshold` pixels, its scale
ratio agrees with the local scale of H at that point, sqrt|det J_H(x1)|, within
`scaleTolerance` octaves, and (when `orientationTolerance` > 0) its orientation
difference agrees with the local rotation of H within that many degrees. The
loop stops when the set no longer changes or after `maxIterations` rounds; the
paper reports that two rounds are typical. The returned inliers are those of the
final H. Each fit runs at most `maxFitIterations` Levenberg-Marquardt steps (it
stops earlier once the cost no longer falls, and is given up when, after 10 steps and
close to Gauss-Newton, fewer than `minInliers` of its matches are within
`inlierThreshold` in x and y: a bin of chance votes). The default, 20, lets a fit started
on one part of a plane reach the minimum of the whole plane; doc/notes.md gives the
measurements behind it.

A broad Hough bin can hold two nearby surfaces (a wall and the pavement below it; the
two faces of a box corner), and one fit then bends to both.
When the converged support has at least `restartSupport` inliers (0: never), the
loop is run again from each half of it (split at the median along its major axis)
and the solution with the lowest truncated quadratic loss over the whole pool,
sum min(d^2, t^2) (MSAC), is kept. When instead a seed of at least `restartSupport`
matches collapsed to less than half of it, the halves of the seed are tried the same
way (a seed holding both faces of a box corner otherwise keeps a few matches of one
face, or is rejected). A restart whose inliers differ from the first solution's in at most 10% is in
the same basin: it stops there and is dropped.
`iterations` counts the rounds of all runs; it is 0 for a pool with fewer usable matches
than `minInliers`, which is rejected without a fit.

Large supports are fitted on samples (every k-th match) where a sample finds the
basin as well as the whole: the first round fits at most 256 of the seed's matches, a
restart's first round at most 128 of its half and its later rounds at most 256. The
first run's later rounds fit every match they collected, and a restart that wins with
more than 256 inliers is run again on all of them, so the returned H is fitted to all
of its support.

A homography is invalid (reject) with fewer than `minInliers` inliers, inlier
points in either image that are nearly collinear, an orientation flip or a
singular Jacobian over the training view, a local scale that varies by more than
`maxScaleChange` over the training view, or non-finite values. A valid one is
accepted when `inlierFraction` is at least `acceptFraction`, and undecided otherwise.
inlierFraction = inliers / max(visible, inliers, minVisible): visible counts the training
keypoints that H maps into the query image at a scale the query's detector reaches. The
floor keeps an H that maps most of the view outside the query, or to below the detector's
scale, from accepting on a handful of inliers among the few keypoints left visible (with
the defaults, acceptance alone then needs 12 inliers, twice minInliers): such a fit stays
undecided (in RECOG3D_HOMOGRAPHY_3D it then needs the 3D check). A zoom onto a part of the
view, with many inliers among few visible keypoints, still accepts.
score = numInliers.
*/
class CV_EXPORTS_W HomographyHoughVerifier : public Algorithm
{
public:
    /** @brief Creates a verifier; every parameter has its setter below.
    @param sigma damping scale, px.
    @param inlierThreshold largest transfer error of an inlier, px.
    @param scaleTolerance largest scale disagreement of an inlier, octaves.
    @param orientationTolerance largest orientation disagreement of an inlier, degrees (0: off).
    @param minInliers fewest inliers of a valid homography (>= 4).
    @param acceptFraction inlier fraction that accepts on its own.
    @param maxIterations cap on the fit / re-collection rounds.
    @param maxFitIterations cap on the Levenberg-Marquardt steps of one fit.
    @param maxScaleChange largest local scale ratio over the training view. */
    CV_WRAP static Ptr<HomographyHoughVerifier> create(double sigma = 1.5, double inlierThreshold = 3.,
                                                       double scaleTolerance = 0.5, double orientationTolerance = 30.,
                                                       int minInliers = 6, double acceptFraction = 0.3,
                                                       int maxIterations = 5, int maxFitIterations = 20,
                                                       double maxScaleChange = 10.);

    /** @brief Fits and verifies one cluster.
    @param queryKeypoints query keypoints (DMatch::queryIdx).
    @param trainKeypoints keypoints of the view (DMatch::trainIdx).
    @param matches the pool: all matches between the query and this view.
    @param seed indices into `matches` of the cluster's matches (the first inlier set).
    @param seedTransform starting model, query = T * train. All zeros: the least-squares
           similarity of the seed matches (default).
    @param trainSize size of the view image (empty: bounds of the training keypoints).
    @param querySize size of the query image (empty: bounds of the query keypoints).
    @return the verification; `inliers` index `matches`. */
    CV_WRAP virtual Verification verify(const std::vector<KeyPoint>& queryKeypoints,
                                        const std::vector<KeyPoint>& trainKeypoints,
                                        const std::vector<DMatch>& matches, const std::vector<int>& seed,
                                        const Matx33d& seedTransform = Matx33d::zeros(),
                                        Size trainSize = Size(), Size querySize = Size()) const = 0;

    //! Scale of the damping f(e/sigma), px (default: create()); see the class description.
    CV_WRAP virtual double getSigma() const = 0;
    //! Sets the damping scale sigma (px, > 0).
    CV_WRAP virtual void setSigma(double px) = 0;
    //! Largest transfer error of an inlier, px (default: create()).
    CV_WRAP virtual double getInlierThreshold() const = 0;
    //! Sets the largest transfer error of an inlier (px, > 0).
    CV_WRAP virtual void setInlierThreshold(double px) = 0;
    //! Largest disagreement, in octaves, between a match's scale ratio and the local scale of H (default: create()).
    CV_WRAP virtual double getScaleTolerance() const = 0;
    //! Sets the scale tolerance (octaves, > 0).
    CV_WRAP virtual void setScaleTolerance(double octaves) = 0;
    //! Largest disagreement, in degrees, with the local rotation of H (0: not checked; default: create()).
    CV_WRAP virtual double getOrientationTolerance() const = 0;
    //! Sets the orientation tolerance (degrees, >= 0; 0 disables the check).
    CV_WRAP virtual void setOrientationTolerance(double degrees) = 0;
    //! Fewest inliers of a valid homography (default: create()).
    CV_WRAP virtual int getMinInliers() const = 0;
    //! Sets the fewest inliers of a valid homography (>= 4).
    CV_WRAP virtual void setMinInliers(int n) = 0;
    //! The inlier fraction that accepts a valid homography on its own (default: create()).
    CV_WRAP virtual double getAcceptFraction() const = 0;
    //! Sets the inlier fraction that accepts (in [0, 1]; 1 leaves every valid H undecided).
    CV_WRAP virtual void setAcceptFraction(double fraction) = 0;
    //! Cap on the fit / re-collection rounds of one run (default: create()).
    CV_WRAP virtual int getMaxIterations() const = 0;
    //! Sets the cap on the fit / re-collection rounds (>= 1).
    CV_WRAP virtual void setMaxIterations(int n) = 0;
    //! Cap on the Levenberg-Marquardt steps of one fit (default: create()).
    CV_WRAP virtual int getMaxFitIterations() const = 0;
    //! Sets the cap on the Levenberg-Marquardt steps of one fit (>= 1).
    CV_WRAP virtual void setMaxFitIterations(int n) = 0;
    //! Largest ratio of the local scale of H between two points of the training view (default: create()).
    CV_WRAP virtual double getMaxScaleChange() const = 0;
    //! Sets the largest local scale ratio over the training view (>= 1).
    CV_WRAP virtual void setMaxScaleChange(double factor) = 0;
    /** Floor on the denominator of inlierFraction, in training keypoints (see the class
    description). Default 40; 0 turns it off. */
    CV_WRAP virtual int getMinVisible() const = 0;
    //! Sets the visible-support floor (keypoints, >= 0); throws below 0.
    CV_WRAP virtual void setMinVisible(int keypoints) = 0;
    //! Supports at least this large are refitted from each half (0: off). Default 40.
    CV_WRAP virtual int getRestartSupport() const = 0;
    //! Sets the support that triggers the refits from each half (>= 0; 0: off).
    CV_WRAP virtual void setRestartSupport(int n) = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_HomographyHoughVerifier"; }
};

//! @}

} // namespace cv

#endif
