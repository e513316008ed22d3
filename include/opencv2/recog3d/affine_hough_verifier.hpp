// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_AFFINE_HOUGH_VERIFIER_HPP
#define OPENCV_RECOG3D_AFFINE_HOUGH_VERIFIER_HPP

#include "opencv2/core.hpp"
#include "opencv2/recog3d/similarity_hough.hpp"
#include "opencv2/recog3d/verification.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

/** @brief Lowe's verification of a Hough cluster by iterative affine least squares
@cite Lowe04 (sections 7.4-7.5), the baseline ("SIFT") classifier of @cite Recog3D.

Starting from the cluster's matches, an affinity is fitted by least squares;
matches that disagree with it by more than half a bin of the SimilarityHough the clusters
come from (location: half of its `locationBin` x view size x scale; orientation: half of its
`orientationBin`; scale: a factor sqrt(`scaleBin`)) are removed, matches of the pool that agree are added
(top-down matching), and the fit is repeated until the set stops changing.
Fewer than three matches reject the cluster, and so does an orientation-reversing
affinity (det < 0: a mirror image is no pose of the view; three matches always fit one).

Acceptance follows Lowe's probability model: with n training keypoints mapped
into the query image, k inliers and p = d l r s the chance that an unrelated
feature agrees with the pose (d: share of database features from this view,
l: location tolerance area over the query area, r: orientation tolerance over
360 degrees, s: scale tolerance over the scale range of one factor `scaleBin`
each way), P(f|not m) is the binomial tail P(X >= k; n, p) and
P(m|f) = P(m) / (P(m) + P(f|not m) (1 - P(m))) with P(m) = `priorProbability`.
score = log10(P(m|f) / (1 - P(m|f))); accepted when P(m|f) >= `minProbability`
and k >= `minInliers`. Sweeping a threshold on score gives the ROC curve.
*/
class CV_EXPORTS_W AffineHoughVerifier : public Algorithm
{
public:
    /** @param minInliers fewest inliers to accept (at least 3: an affinity has six unknowns).
    @param minProbability accept when P(m|f) reaches this, in [0, 1].
    @param priorProbability P(m), the prior that a cluster is a true object, in (0, 1).
    @param maxIterations cap on the fit / re-collection rounds, at least 1.
    @param hough the Hough transform whose clusters are verified: the tolerances are half of its
    bins, read at every call, so they follow its setters (empty: a SimilarityHough of its own,
    with the default bins). HoughRecognizer passes its own. */
    CV_WRAP static Ptr<AffineHoughVerifier> create(int minInliers = 3, double minProbability = 0.98,
                                                   double priorProbability = 0.01, int maxIterations = 10,
                                                   const Ptr<SimilarityHough>& hough = Ptr<SimilarityHough>());

    /** @brief Verifies one cluster.
    @param queryKeypoints query keypoints (DMatch::queryIdx).
    @param trainKeypoints keypoints of the cluster's view (DMatch::trainIdx).
    @param matches the pool: all matches between the query and this view.
    @param seed indices into `matches` of the cluster's own matches.
    @param trainSize size of the view image.
    @param querySize size of the query image (empty: bounds taken from the query keypoints).
    @param databaseShare share of all database features that belong to this view (d above).
    @return the verification; `inliers` index `matches`. */
    CV_WRAP virtual Verification verify(const std::vector<KeyPoint>& queryKeypoints,
                                        const std::vector<KeyPoint>& trainKeypoints,
                                        const std::vector<DMatch>& matches, const std::vector<int>& seed,
                                        Size trainSize, Size querySize, double databaseShare = 1.) const = 0;

    /** @brief Lowe's probability model alone, for a transform fitted elsewhere (for example H1 of
    HomographyHoughVerifier): the decision verify() would take for `transform` with `numInliers`
    inliers. The location tolerance uses the transform's local scale (the square root of its
    Jacobian's determinant) at the centre of the view; for an affinity this is what verify() uses.
    @param queryKeypoints query keypoints (bounds of the query when `querySize` is empty).
    @param trainKeypoints keypoints of the view (n: those the transform maps into the query).
    @param transform query = transform * train.
    @param numInliers k, the transform's inlier count (>= 0).
    @param trainSize size of the view image.
    @param querySize size of the query image.
    @param databaseShare share of all database features that belong to this view.
    @return transform, numInliers, inlierFraction, score, probability and decision filled; `inliers`
    empty. A non-finite or singular transform, or no inliers, gives VERIFY_REJECT with score 0. */
    CV_WRAP virtual Verification evaluate(const std::vector<KeyPoint>& queryKeypoints,
                                          const std::vector<KeyPoint>& trainKeypoints, const Matx33d& transform,
                                          int numInliers, Size trainSize, Size querySize,
                                          double databaseShare = 1.) const = 0;

    //! Fewest inliers to accept (default: create()).
    CV_WRAP virtual int getMinInliers() const = 0;
    //! Sets the fewest inliers to accept (>= 3; throws otherwise).
    CV_WRAP virtual void setMinInliers(int n) = 0;
    //! The P(m|f) needed to accept (default: create()).
    CV_WRAP virtual double getMinProbability() const = 0;
    //! Sets the P(m|f) needed to accept, in [0, 1].
    CV_WRAP virtual void setMinProbability(double p) = 0;
    //! The prior P(m) of Lowe's model (default: create()).
    CV_WRAP virtual double getPriorProbability() const = 0;
    //! Sets the prior P(m), in (0, 1).
    CV_WRAP virtual void setPriorProbability(double p) = 0;
    //! Cap on the fit / re-collection rounds (default: create()).
    CV_WRAP virtual int getMaxIterations() const = 0;
    //! Sets the cap on the fit / re-collection rounds (>= 1).
    CV_WRAP virtual void setMaxIterations(int n) = 0;
    //! The Hough transform whose bins give the tolerances (shared, not a copy); see create().
    CV_WRAP virtual Ptr<SimilarityHough> getHough() const = 0;
    //! Sets the Hough transform whose bins give the tolerances (not empty).
    CV_WRAP virtual void setHough(const Ptr<SimilarityHough>& hough) = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_AffineHoughVerifier"; }
};

//! @}

} // namespace cv

#endif
