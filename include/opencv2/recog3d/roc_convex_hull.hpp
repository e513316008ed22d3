// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#ifndef OPENCV_RECOG3D_ROC_CONVEX_HULL_HPP
#define OPENCV_RECOG3D_ROC_CONVEX_HULL_HPP

#include "opencv2/core.hpp"

namespace cv {

//! @addtogroup recog3d
//! @{

//! One ROC point of a named classifier at a score threshold.
struct CV_EXPORTS_W_SIMPLE RocPoint
{
    //! The point (0, 0) of an unnamed classifier.
    CV_WRAP RocPoint() : fpr(0.), tpr(0.), threshold(0.) {}
    //! A point of `classifier` at `threshold`.
    CV_WRAP RocPoint(const String& classifier_, double fpr_, double tpr_, double threshold_)
        : classifier(classifier_), fpr(fpr_), tpr(tpr_), threshold(threshold_) {}
    //! name of the classifier
    CV_PROP_RW String classifier;
    //! false positive rate, in [0, 1]
    CV_PROP_RW double fpr;
    //! true positive rate, in [0, 1]
    CV_PROP_RW double tpr;
    //! the score threshold that gives this point
    CV_PROP_RW double threshold;
};

/** @brief An operating point on the ROC convex hull: use `first` with probability
`weightFirst`, else `second` (the weighted coin toss of @cite Provost01). When the
optimum is a hull vertex, both are that vertex and weightFirst = 1. */
struct CV_EXPORTS_W_SIMPLE RocOperatingPoint
{
    CV_WRAP RocOperatingPoint() : weightFirst(1.), fpr(0.), tpr(0.) {}
    //! the classifier point to use with probability weightFirst
    CV_PROP_RW RocPoint first;
    //! the other classifier point
    CV_PROP_RW RocPoint second;
    //! probability of using `first`, in [0, 1]
    CV_PROP_RW double weightFirst;
    CV_PROP_RW double fpr; //!< expected FPR of the mixture
    CV_PROP_RW double tpr; //!< expected TPR of the mixture
};

/** @brief The ROC convex hull of several classifiers, section 3.3 of @cite Recog3D.

The hull runs from (0,0) to (1,1) (the trivial classifiers "never" and "always"
are always on it). For costs C_fp, C_fn and class counts NEG, POS the iso-performance
slope is m = C_fp NEG / (C_fn POS) (Eq. 8); the optimal classifier is the hull
vertex where the hull's slope passes m. To run at a given FPR between two
vertices, choose between them by a coin toss weighted by the distance of the
target FPR from each.
*/
class CV_EXPORTS_W RocConvexHull : public Algorithm
{
public:
    //! An empty hull: only the trivial classifiers (0,0) and (1,1).
    CV_WRAP static Ptr<RocConvexHull> create();

    //! Adds one point; FPR and TPR must lie in [0, 1].
    CV_WRAP virtual void addPoint(const String& classifier, double fpr, double tpr, double threshold = 0.) = 0;
    //! Adds a curve (equal-length arrays).
    CV_WRAP virtual void addCurve(const String& classifier, const std::vector<double>& fpr,
                                  const std::vector<double>& tpr, const std::vector<double>& thresholds) = 0;
    //! The hull vertices ordered by FPR, (0,0) first and (1,1) last.
    CV_WRAP virtual std::vector<RocPoint> hull() const = 0;
    //! Eq. 8.
    CV_WRAP static double isoPerformanceSlope(double costFalsePositive, double costFalseNegative, double negatives,
                                              double positives);
    /** @brief The optimal operating point for an iso-performance slope m: the hull vertex where the
    slope of the hull passes m. When m equals the slope of a hull edge (within 1e-9), every point of
    that edge is optimal; the edge's midpoint mixture is returned. */
    CV_WRAP virtual RocOperatingPoint optimalPoint(double slope) const = 0;
    //! The hull point at a target FPR, as a mixture of the two vertices around it.
    CV_WRAP virtual RocOperatingPoint pointAtFpr(double fpr) const = 0;
    /** @brief Realises a mixture: the classifier to use for one decision, drawn with `rng`
    (seed it for repeatable runs). Returns `op.first` with probability op.weightFirst. */
    static RocPoint draw(const RocOperatingPoint& op, RNG& rng);
    /** @brief The same choice from a uniform number u in [0, 1) the caller drew (e.g. Python's
    random.random()): `op.first` when u < op.weightFirst, else `op.second`. */
    CV_WRAP static RocPoint choose(const RocOperatingPoint& op, double u);
    //! Removes every added point.
    CV_WRAP virtual void clear() CV_OVERRIDE = 0;

    //! The node name of this algorithm in files written by Algorithm::save().
    String getDefaultName() const CV_OVERRIDE { return "Recog3D_RocConvexHull"; }
};

//! @}

} // namespace cv

#endif
