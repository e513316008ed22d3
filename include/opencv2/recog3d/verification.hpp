// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_VERIFICATION_HPP
#define OPENCV_RECOG3D_VERIFICATION_HPP

#include "opencv2/core.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

/** @brief Outcome of verifying one Hough cluster.

The paper @cite Recog3D (3.2.1) distinguishes three outcomes of the homography
fit: a large share of the training view is explained (accept), no valid model
exists (reject), or a valid model with modest support (undecided, resolved by the
two-plane 3D check).
*/
enum VerificationDecision
{
    VERIFY_REJECT = 0,    //!< no valid transform explains the cluster
    VERIFY_ACCEPT = 1,    //!< the transform is valid and well supported
    VERIFY_UNDECIDED = 2  //!< valid transform, but too little of the view is explained to accept it alone
};

/** @brief Result of one geometric verification (affine or homography).

`inliers` index the `matches` pool given to the verifier; `transform` maps
training-view points to query points.
*/
struct CV_EXPORTS_W_SIMPLE Verification
{
    CV_WRAP Verification() : decision(VERIFY_REJECT), numInliers(0), inlierFraction(0.), score(0.), probability(0.), cost(0.),
        iterations(0), transform(Matx33d::eye()) {}

    CV_PROP_RW int decision;          //!< a VerificationDecision
    CV_PROP_RW int numInliers;        //!< size of `inliers`
    CV_PROP_RW double inlierFraction; //!< inliers over the training keypoints the transform maps into the query image
    /** Confidence, higher is better. Affine: Lowe's log-odds log10(P(m|f)/(1-P(m|f))).
    Homography: the inlier count. */
    CV_PROP_RW double score;
    CV_PROP_RW double probability;    //!< affine only: Lowe's P(m|f) (Lowe 2004, 7.4); 0 elsewhere
    CV_PROP_RW double cost;           //!< final cost: mean squared damped residual (homography) or residual (affine), px^2
    CV_PROP_RW int iterations;        //!< outer (fit + re-collection) rounds run, restarts included
    CV_PROP_RW Matx33d transform;     //!< query = transform * train
    CV_PROP_RW std::vector<int> inliers; //!< indices into the match pool
};

//! @}

} // namespace cv

#endif
