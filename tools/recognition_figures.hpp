// The figures of example_recog3d_evaluate, on the library's one definition of the rates
// (cv::recognitionRoc): TPR at a bounded FPR, the partial AUC, and their bootstrap intervals.
#ifndef RECOG3D_SAMPLES_RECOGNITION_FIGURES_HPP
#define RECOG3D_SAMPLES_RECOGNITION_FIGURES_HPP

#include <opencv2/recog3d.hpp>

#include <algorithm>
#include <cmath>
#include <functional>
#include <string>
#include <vector>

namespace recog3d_samples {

//! Each image's report: a label (empty: none) and its score.
struct Reports
{
    std::vector<cv::String> label;
    std::vector<double> score;
};

//! An ROC curve: one point per threshold, FPR non-decreasing.
struct Curve
{
    std::vector<double> threshold, fpr, tpr, mir;  // mir: the wrong-label rate
};

inline Curve curveOf(const std::vector<cv::RecognitionRates>& points)
{
    Curve c;
    for (const cv::RecognitionRates& r : points)
    {
        c.threshold.push_back(r.threshold);
        c.fpr.push_back(r.fpr);
        c.tpr.push_back(r.tpr);
        c.mir.push_back(r.wrongLabelRate);
    }
    return c;
}

inline Curve rocCurve(const Reports& r, const std::vector<cv::String>& truth)
{
    return curveOf(cv::recognitionRoc(r.label, r.score, truth));
}

/** The point of highest TPR with FPR <= bound (and, when `boundWrongLabels`, a wrong-label rate <=
bound too): its TPR and wrong-label rate. */
struct BoundedPoint
{
    double tpr = 0, mir = 0;
    int index = -1;  // into the curve; -1: none within the bound
};

inline BoundedPoint tprWithin(const Curve& c, double bound, bool boundWrongLabels)
{
    BoundedPoint b;
    for (size_t k = 0; k < c.tpr.size(); k++)
        if (c.fpr[k] <= bound && (!boundWrongLabels || c.mir[k] <= bound) && (b.index < 0 || c.tpr[k] > b.tpr))
        {
            b.tpr = c.tpr[k];
            b.mir = c.mir[k];
            b.index = (int)k;
        }
    return b;
}

/** The area under (FPR, TPR) from (0, 0) through the points (straight between them, flat after the
last) up to FPR = maxFpr, over maxFpr: the mean TPR on [0, maxFpr]. maxFpr = 1 is the AUC. */
inline double partialAuc(const Curve& c, double maxFpr)
{
    double area = 0, x = 0, y = 0;
    for (size_t k = 0; k < c.fpr.size() && x < maxFpr; k++)
    {
        const double x1 = std::min(c.fpr[k], maxFpr);
        const double y1 = c.fpr[k] > x ? y + (c.tpr[k] - y) * (x1 - x) / (c.fpr[k] - x) : c.tpr[k];
        area += (x1 - x) * (y + y1) * 0.5;
        x = x1;
        y = c.fpr[k] <= maxFpr ? c.tpr[k] : y1;
    }
    return (area + (maxFpr - x) * y) / maxFpr;
}

//! The bounds at which the robust figures are reported.
const double kFprBounds[] = { 0.01, 0.05 };
const double kPartialAucFpr = 0.1;

//! One method's figures on one set of images.
struct Figures
{
    double tprAtFpr0 = 0, auc = 0, pauc = 0, productAccuracy = 0, fprAtDefault = 0;
    double tprWithinBound[2] = { 0, 0 }, mirWithinBound[2] = { 0, 0 };
};

/** The figures of a curve, and of the reports at the method's default acceptance (`accepted`:
the label it reports there, empty for none). */
inline Figures figuresOf(const Curve& c, const std::vector<cv::String>& accepted, const std::vector<cv::String>& truth)
{
    Figures f;
    f.tprAtFpr0 = tprWithin(c, 0., true).tpr;
    f.auc = partialAuc(c, 1.);
    f.pauc = partialAuc(c, kPartialAucFpr);
    for (int b = 0; b < 2; b++)
    {
        const BoundedPoint p = tprWithin(c, kFprBounds[b], false);
        f.tprWithinBound[b] = p.tpr;
        f.mirWithinBound[b] = p.mir;
    }
    const cv::RecognitionRates atDefault = cv::recognitionRates(accepted, truth);
    f.productAccuracy = atDefault.tpr;
    f.fprAtDefault = atDefault.fpr;
    return f;
}

//! The figures as a list, in a fixed order (for the bootstrap's intervals).
inline std::vector<double> asList(const Figures& f)
{
    return { f.tprAtFpr0, f.auc, f.pauc, f.productAccuracy, f.fprAtDefault, f.tprWithinBound[0], f.mirWithinBound[0],
             f.tprWithinBound[1], f.mirWithinBound[1] };
}
const char* const kFigureNames[] = { "tpr_at_fpr0", "auc", "pauc_0.1", "product_accuracy", "fpr_at_default",
                                     "tpr_at_fpr_0.01", "wrong_label_at_fpr_0.01", "tpr_at_fpr_0.05",
                                     "wrong_label_at_fpr_0.05" };
const int kNumFigures = 9;

//! The resamples of the bootstrap: each draws as many images as there are, with replacement (seeded).
inline std::vector<std::vector<int> > bootstrapSamples(int nImages, int resamples, uint64 seed)
{
    cv::RNG rng(seed);
    std::vector<std::vector<int> > samples(resamples, std::vector<int>(nImages));
    for (std::vector<int>& s : samples)
        for (int& i : s)
            i = rng.uniform(0, nImages);
    return samples;
}

template <typename T> std::vector<T> pick(const std::vector<T>& v, const std::vector<int>& idx)
{
    std::vector<T> out;
    out.reserve(idx.size());
    for (int i : idx)
        out.push_back(v[i]);
    return out;
}

//! The 2.5% and 97.5% percentiles of each figure over the resamples, as [lo, hi] per figure.
struct Interval
{
    double lo = 0, hi = 0;
};

inline std::vector<Interval> percentileIntervals(std::vector<std::vector<double> > perResample)
{
    if (perResample.empty())
        return {};
    const size_t n = perResample.size(), nFig = perResample[0].size();
    std::vector<Interval> out(nFig);
    std::vector<double> v(n);
    for (size_t f = 0; f < nFig; f++)
    {
        for (size_t r = 0; r < n; r++)
            v[r] = perResample[r][f];
        std::sort(v.begin(), v.end());
        out[f].lo = v[(size_t)std::floor(0.025 * (n - 1))];
        out[f].hi = v[(size_t)std::ceil(0.975 * (n - 1))];
    }
    return out;
}

/** 95% intervals of `figures(sample)` over the resamples of the images: `figures` maps a list of
image indices (with repeats) to a list of numbers. */
inline std::vector<Interval> bootstrap(const std::vector<std::vector<int> >& samples,
                                       const std::function<std::vector<double>(const std::vector<int>&)>& figures)
{
    std::vector<std::vector<double> > perResample;
    perResample.reserve(samples.size());
    for (const std::vector<int>& s : samples)
        perResample.push_back(figures(s));
    return percentileIntervals(perResample);
}

} // namespace recog3d_samples

#endif
