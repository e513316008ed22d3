// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// ROC convex hull (Provost & Fawcett): the upper hull of all classifiers' ROC
// points together with (0,0) and (1,1), and the iso-performance tangent.
#include "precomp.hpp"

namespace cv {
namespace {

const double kSlopeTolerance = 1e-9;

double cross(const RocPoint& o, const RocPoint& a, const RocPoint& b)
{
    return (a.fpr - o.fpr) * (b.tpr - o.tpr) - (a.tpr - o.tpr) * (b.fpr - o.fpr);
}

class RocConvexHullImpl CV_FINAL : public RocConvexHull
{
public:
    void addPoint(const String& classifier, double fpr, double tpr, double threshold) CV_OVERRIDE
    {
        CV_Check(fpr, fpr >= 0 && fpr <= 1, "fpr must be in [0, 1]");
        CV_Check(tpr, tpr >= 0 && tpr <= 1, "tpr must be in [0, 1]");
        points_.push_back(RocPoint(classifier, fpr, tpr, threshold));
    }

    void addCurve(const String& classifier, const std::vector<double>& fpr, const std::vector<double>& tpr,
                  const std::vector<double>& thresholds) CV_OVERRIDE
    {
        CV_CheckEQ(fpr.size(), tpr.size(), "fpr and tpr must have the same length");
        CV_CheckEQ(fpr.size(), thresholds.size(), "fpr and thresholds must have the same length");
        for (size_t i = 0; i < fpr.size(); i++)
            addPoint(classifier, fpr[i], tpr[i], thresholds[i]);
    }

    std::vector<RocPoint> hull() const CV_OVERRIDE
    {
        std::vector<RocPoint> pts(points_);
        pts.push_back(RocPoint("never", 0, 0, DBL_MAX));
        pts.push_back(RocPoint("always", 1, 1, -DBL_MAX));
        // Sort by FPR, then by TPR descending so that the best point of a column comes first.
        std::stable_sort(pts.begin(), pts.end(), [](const RocPoint& a, const RocPoint& b) {
            return a.fpr != b.fpr ? a.fpr < b.fpr : a.tpr > b.tpr;
        });
        std::vector<RocPoint> h;
        for (const RocPoint& p : pts)
        {
            if (!h.empty() && h.back().fpr == p.fpr)
                continue;  // a lower point at the same FPR is dominated
            while (h.size() >= 2 && cross(h[h.size() - 2], h.back(), p) >= 0)
                h.pop_back();
            h.push_back(p);
        }
        // (0,0) may have been dropped for a point (0, tpr); the hull still starts at FPR 0.
        return h;
    }

    RocOperatingPoint optimalPoint(double slope) const CV_OVERRIDE
    {
        CV_Check(slope, slope >= 0 && std::isfinite(slope), "slope must be finite and non-negative");
        const std::vector<RocPoint> h = hull();
        RocOperatingPoint op;
        // Walk the edges while they are steeper than m: the optimum is where the slope passes m.
        size_t i = 0;
        for (; i + 1 < h.size(); i++)
        {
            const double edge = (h[i + 1].tpr - h[i].tpr) / (h[i + 1].fpr - h[i].fpr);
            if (std::abs(edge - slope) <= kSlopeTolerance * std::max(1., slope))
            {
                op.first = h[i];
                op.second = h[i + 1];
                op.weightFirst = 0.5;
                op.fpr = 0.5 * (h[i].fpr + h[i + 1].fpr);
                op.tpr = 0.5 * (h[i].tpr + h[i + 1].tpr);
                return op;
            }
            if (edge < slope)
                break;
        }
        op.first = op.second = h[i];
        op.fpr = h[i].fpr;
        op.tpr = h[i].tpr;
        return op;
    }

    RocOperatingPoint pointAtFpr(double fpr) const CV_OVERRIDE
    {
        CV_Check(fpr, fpr >= 0 && fpr <= 1, "fpr must be in [0, 1]");
        const std::vector<RocPoint> h = hull();
        RocOperatingPoint op;
        size_t i = 0;
        while (i + 1 < h.size() && h[i + 1].fpr < fpr)
            i++;
        if (h[i].fpr >= fpr || i + 1 == h.size())
        {
            op.first = op.second = h[i];
            op.fpr = h[i].fpr;
            op.tpr = h[i].tpr;
            return op;
        }
        const RocPoint& a = h[i];
        const RocPoint& b = h[i + 1];
        // Weight of each classifier: the distance of the target from the other one.
        op.first = a;
        op.second = b;
        op.weightFirst = (b.fpr - fpr) / (b.fpr - a.fpr);
        op.fpr = fpr;
        op.tpr = op.weightFirst * a.tpr + (1 - op.weightFirst) * b.tpr;
        return op;
    }

    void clear() CV_OVERRIDE { points_.clear(); }

private:
    std::vector<RocPoint> points_;
};

} // namespace

Ptr<RocConvexHull> RocConvexHull::create() { return makePtr<RocConvexHullImpl>(); }

double RocConvexHull::isoPerformanceSlope(double costFalsePositive, double costFalseNegative, double negatives,
                                          double positives)
{
    CV_Check(costFalseNegative, costFalseNegative > 0, "costFalseNegative must be positive");
    CV_Check(positives, positives > 0, "positives must be positive");
    CV_Check(costFalsePositive, costFalsePositive >= 0, "costFalsePositive must be >= 0");
    CV_Check(negatives, negatives >= 0, "negatives must be >= 0");
    return costFalsePositive * negatives / (costFalseNegative * positives);
}

RocPoint RocConvexHull::draw(const RocOperatingPoint& op, RNG& rng)
{
    return choose(op, rng.uniform(0., 1.));
}

RocPoint RocConvexHull::choose(const RocOperatingPoint& op, double u)
{
    CV_Check(u, u >= 0. && u < 1., "u must be a uniform number in [0, 1)");
    return u < op.weightFirst ? op.first : op.second;
}

} // namespace cv
