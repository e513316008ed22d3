// example_recog3d_evaluate: the recognition experiments of the paper (sections 3.3
// and 4) on a dataset of training views and test images, every method on the same
// keypoints, descriptors and matches, in one run.
#include <opencv2/recog3d.hpp>
#include <opencv2/calib3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>
#include <opencv2/core/utils/filesystem.hpp>

#include "sample_common.hpp"

#include <algorithm>
#include <cfloat>
#include <atomic>
#include <fstream>
#include <iomanip>
#include <iostream>
#include <mutex>

namespace {

using namespace recog3d_samples;

const char* kKeys =
    "{help h usage ? |      | print this help }"
    "{dataset        |      | folder with train.csv and test.csv }"
    "{out            |      | output folder (created) }"
    "{methods        | lowe,homography,homography3d,combined,opencv_ransac,opencv_magsac | methods to run }"
    "{threads        | -1   | worker threads (-1: OpenCV's default) }"
    "{cost-ratio     | 1    | C_fp / C_fn for the combined operating point (Eq. 8) }"
    "{folds          | 5    | combined: its operating threshold for each fold is calibrated on the other folds }"
    "{peer-min-inliers | 10 | default acceptance of the opencv_* peers: at least this many inliers }"
    "{accept-fraction | -1  | HomographyHoughVerifier acceptFraction (-1: the library default) }"
    "{ambiguity-ratio | -1  | HoughRecognizer ambiguityRatio, the object-level ratio test (-1: the default) }"
    "{distinctiveness | -1  | ViewDatabase distinctiveness, the training-side ratio test (-1: the default) }"
    "{second-plane   | 1    | 0: no second-plane search (maxSecondClusters 0, no robust second seed) }"
    "{limit          | 0    | use only the first N test images (0: all) }";

const char* kDefinitions =
    "Every method gives each test image its best detection (label, view, score; higher = more\n"
    "confident) or none. lowe: Hough + affine (score: Lowe's log-odds); homography: Hough +\n"
    "HomographyHoughVerifier (score: inliers); homography3d: accepted homographies or undecided\n"
    "ones confirmed by the two-plane check (score: inliers of H1 + H2); combined: RECOG3D_COMBINED,\n"
    "both verdicts from one pass (score: strict candidates in [1, 2), lenient-only in [0, 1));\n"
    "its default acceptance is HoughRecognizer::calibrateDetections() at cost-ratio, fitted for\n"
    "each of `folds` seeded folds on the other folds' images only; opencv_ransac / opencv_magsac:\n"
    "findHomography (RANSAC /\n"
    "USAC_MAGSAC, 3 px) on each training view's matches, score = inliers, best view wins.\n"
    "TPR(t): positives whose best detection has the right label and score >= t, over positives.\n"
    "FPR(t): negatives with a detection of score >= t, over negatives.\n"
    "MIR(t): positives with a wrong label at score >= t, over positives (false positives too).\n"
    "tpr_at_fpr0: the largest TPR(t) with FPR(t) = 0 and MIR(t) = 0.\n"
    "auc: area under (FPR, TPR) from (0,0) over all thresholds, then flat to FPR = 1.\n"
    "product_accuracy: positives whose best detection at the method's default acceptance\n"
    "has the right label (ours: what the recognizer returns; peers: >= peer-min-inliers).\n"
    "view_accuracy: the same for the training view, where test.csv has a view column.\n"
    "added_over_lowe: positives that a method labels right at its tpr_at_fpr0 threshold and lowe\n"
    "does not at its own (for combined: how many of them only the strict verdict supports).\n";

struct Features
{
    std::vector<cv::KeyPoint> keypoints;
    cv::Mat descriptors;
    cv::Size size;
};

struct Best
{
    bool found = false;
    std::string label;
    int view = -1;
    double score = 0;
    int inliers = 0;
    double inlierFraction = -1;  // ours only
    bool accepted = false; // at the method's default acceptance
    // Ours: the verdicts behind the detection (why the strict check did or did not pass).
    int support = 0;
    double lenientScore = 0;
    int h1Decision = -1;
    int twoPlaneDecision = -1, twoPlaneFlags = 0, inliers2 = 0, secondSeeds = 0;
    double eq7 = -1, sampson = -1, parallax = -1, relativeError = -1, parallaxPx = -1;
};

struct Curve
{
    std::vector<double> threshold, fpr, tpr, mir;
};

struct MethodResult
{
    std::string name;
    std::vector<Best> best;
    double verifyMs = 0;
    Curve curve;
};

//! Parallel loop with a progress line on stderr.
template <typename Body> void runParallel(const std::string& what, int n, const Body& body)
{
    std::atomic<int> done(0);
    std::mutex printing;
    cv::parallel_for_(cv::Range(0, n), [&](const cv::Range& r) {
        for (int i = r.start; i < r.end; i++)
        {
            body(i);
            const int d = ++done;
            if (d == n || d % std::max(1, n / 10) == 0)
            {
                std::lock_guard<std::mutex> lock(printing);
                std::cerr << "  " << what << ": " << d << "/" << n << std::endl;
            }
        }
    });
}

Features extract(const cv::Ptr<cv::ViewDatabase>& db, const std::string& path)
{
    Features f;
    const cv::Mat image = cv::imread(path, cv::IMREAD_GRAYSCALE);
    if (image.empty())
        CV_Error(cv::Error::StsError, "cannot read image " + path);
    f.size = image.size();
    db->detectAndCompute(image, f.keypoints, f.descriptors);
    return f;
}

//! What an OpenCV user writes today: findHomography per training view, most inliers wins.
Best peerBest(int method, const Features& q, const std::vector<cv::DMatch>& matches,
              const cv::Ptr<cv::ViewDatabase>& db, int minInliers)
{
    std::map<int, std::pair<std::vector<cv::Point2f>, std::vector<cv::Point2f> > > byView;
    for (const cv::DMatch& m : matches)
    {
        auto& pts = byView[m.imgIdx];
        pts.first.push_back(db->viewKeypoints()[m.imgIdx][m.trainIdx].pt);
        pts.second.push_back(q.keypoints[m.queryIdx].pt);
    }
    Best b;
    for (const auto& kv : byView)
    {
        if (kv.second.first.size() < 4)
            continue;
        std::vector<uchar> mask;
        cv::setRNGSeed(0x5eed);  // RANSAC samples through cv::theRNG(): repeatable per call
        const cv::Mat H = cv::findHomography(kv.second.first, kv.second.second, method, 3., mask);
        if (H.empty())
            continue;
        const int inliers = cv::countNonZero(mask);
        if (inliers >= 4 && (!b.found || inliers > b.inliers))
        {
            b.found = true;
            b.view = kv.first;
            b.label = db->getLabel(kv.first);
            b.inliers = inliers;
            b.score = inliers;
            b.accepted = inliers >= minInliers;
        }
    }
    return b;
}

//! Best detections at score >= threshold (and accepted, when asked) by outcome.
struct Outcome
{
    int tp = 0, fp = 0, mi = 0; // right label, detection on a negative, wrong label on a positive
};

Outcome countAt(const std::vector<Best>& best, const std::vector<std::string>& truth, double threshold,
                bool acceptedOnly)
{
    Outcome o;
    for (size_t i = 0; i < best.size(); i++)
    {
        if (!best[i].found || best[i].score < threshold || (acceptedOnly && !best[i].accepted))
            continue;
        if (truth[i].empty())
            o.fp++;
        else if (best[i].label == truth[i])
            o.tp++;
        else
            o.mi++;
    }
    return o;
}

void addPoint(Curve& c, double threshold, const Outcome& o, int pos, int neg)
{
    c.threshold.push_back(threshold);
    c.fpr.push_back(neg ? (double)o.fp / neg : 0.);
    c.tpr.push_back(pos ? (double)o.tp / pos : 0.);
    c.mir.push_back(pos ? (double)o.mi / pos : 0.);
}

Curve rocCurve(const std::vector<Best>& best, const std::vector<std::string>& truth, int pos, int neg)
{
    std::vector<double> scores;
    for (const Best& b : best)
        if (b.found)
            scores.push_back(b.score);
    std::sort(scores.begin(), scores.end(), std::greater<double>());
    scores.erase(std::unique(scores.begin(), scores.end()), scores.end());
    Curve c;
    for (double t : scores)
        addPoint(c, t, countAt(best, truth, t, false), pos, neg);
    return c;
}

//! The point of the curve with the largest TPR at FPR = 0 and MIR = 0 (the first of equals), or -1.
int pointAtFpr0(const Curve& c)
{
    int best = -1;
    for (size_t k = 0; k < c.tpr.size(); k++)
        if (c.fpr[k] == 0 && c.mir[k] == 0 && (best < 0 || c.tpr[k] > c.tpr[best]))
            best = (int)k;
    return best;
}

double tprAtFpr0(const Curve& c)
{
    const int k = pointAtFpr0(c);
    return k < 0 ? 0. : c.tpr[k];
}

double auc(const Curve& c)
{
    double area = 0, x = 0, y = 0;
    for (size_t k = 0; k < c.fpr.size(); k++)
    {
        area += (c.fpr[k] - x) * (c.tpr[k] + y) * 0.5;
        x = c.fpr[k];
        y = c.tpr[k];
    }
    return area + (1. - x) * y;
}

//! The score at which a curve reaches tpr_at_fpr0 (DBL_MAX when it never does).
double thresholdAtFpr0(const Curve& c)
{
    const int k = pointAtFpr0(c);
    return k < 0 || c.tpr[k] == 0 ? DBL_MAX : c.threshold[k];
}

//! Positives labelled right at score >= threshold.
std::vector<char> correctAbove(const std::vector<Best>& best, const std::vector<std::string>& truth, double threshold)
{
    std::vector<char> out(best.size(), 0);
    for (size_t i = 0; i < best.size(); i++)
        out[i] = best[i].found && !truth[i].empty() && best[i].label == truth[i] && best[i].score >= threshold;
    return out;
}

struct Fold
{
    int images = 0;
    cv::RocOperatingPoint op;
};

/** The combined method's default acceptance: each image is accepted at the threshold that
calibrateDetections() fits on the images of the other folds (a seeded split), never on its own. */
std::vector<Fold> crossCalibrate(const cv::Ptr<cv::HoughRecognizer>& rec, std::vector<Best>& best,
                                 const std::vector<std::string>& truth, int folds, double costRatio)
{
    const int n = (int)best.size();
    std::vector<int> fold(n);
    for (int i = 0; i < n; i++)
        fold[i] = i % folds;
    cv::RNG rng(0x5eed);
    for (int i = n - 1; i > 0; i--)
        std::swap(fold[i], fold[rng.uniform(0, i + 1)]);
    std::vector<Fold> out(folds);
    for (int f = 0; f < folds; f++)
    {
        std::vector<cv::Detection> others;
        std::vector<cv::String> labels;
        for (int i = 0; i < n; i++)
        {
            if (fold[i] == f)
            {
                out[f].images++;
                continue;
            }
            cv::Detection d;
            if (best[i].found)
            {
                d.view = best[i].view;
                d.label = best[i].label;
                d.score = best[i].score;
            }
            others.push_back(d);
            labels.push_back(truth[i]);
        }
        out[f].op = rec->calibrateDetections(others, labels, costRatio);
        for (int i = 0; i < n; i++)
            if (fold[i] == f)
                best[i].accepted = best[i].found && best[i].score >= out[f].op.first.threshold;
    }
    return out;
}

/** The ROC curves where they differ: FPR from 0 to kRocMaxFpr (curves are cut there), a
marker where a curve is a single point, and each method's TPR at FPR 0 on the axis and in
the legend. The dashed line is the convex hull of all the curves. */
const double kRocMaxFpr = 0.3;

void drawRoc(const std::vector<MethodResult>& methods, const std::vector<cv::RocPoint>& hull,
             const std::string& path)
{
    const int W = 820, H = 640, left = 70, right = 300, top = 30, bottom = 60;
    const int pw = W - left - right, ph = H - top - bottom;
    cv::Mat img(H, W, CV_8UC3, cv::Scalar::all(255));
    auto toPx = [&](double fpr, double tpr) {
        return cv::Point(left + cvRound(std::min(fpr, kRocMaxFpr) / kRocMaxFpr * pw), top + cvRound((1 - tpr) * ph));
    };
    // A polyline of (fpr, tpr) points, cut where it leaves the plotted FPR range.
    auto clipped = [&](const std::vector<cv::Point2d>& pts) {
        std::vector<cv::Point> out;
        for (size_t j = 0; j < pts.size(); j++)
        {
            if (pts[j].x <= kRocMaxFpr)
            {
                out.push_back(toPx(pts[j].x, pts[j].y));
                continue;
            }
            if (j > 0 && pts[j - 1].x < kRocMaxFpr)
            {
                const double u = (kRocMaxFpr - pts[j - 1].x) / (pts[j].x - pts[j - 1].x);
                out.push_back(toPx(kRocMaxFpr, pts[j - 1].y + u * (pts[j].y - pts[j - 1].y)));
            }
            break;
        }
        return out;
    };
    for (int k = 0; k <= 6; k++)
    {
        const double v = k * kRocMaxFpr / 6;
        cv::line(img, toPx(v, 0), toPx(v, 1), cv::Scalar::all(230), 1);
        cv::putText(img, cv::format("%.2f", v), toPx(v, 0) + cv::Point(-14, 18), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar::all(0), 1, cv::LINE_AA);
    }
    for (int k = 0; k <= 10; k++)
    {
        const double v = k / 10.;
        cv::line(img, toPx(0, v), toPx(kRocMaxFpr, v), cv::Scalar::all(230), 1);
        cv::putText(img, cv::format("%.1f", v), toPx(0, v) + cv::Point(-32, 4), cv::FONT_HERSHEY_SIMPLEX, 0.4,
                    cv::Scalar::all(0), 1, cv::LINE_AA);
    }
    cv::rectangle(img, toPx(0, 1), toPx(kRocMaxFpr, 0), cv::Scalar::all(0), 1);
    cv::putText(img, cv::format("false positive rate (0 to %.1f)", kRocMaxFpr), cv::Point(left + pw / 2 - 120, H - 15),
                cv::FONT_HERSHEY_SIMPLEX, 0.55, cv::Scalar::all(0), 1, cv::LINE_AA);
    cv::Mat label(20, ph, CV_8UC3, cv::Scalar::all(255));
    cv::putText(label, "true positive rate", cv::Point(ph / 2 - 75, 15), cv::FONT_HERSHEY_SIMPLEX, 0.55,
                cv::Scalar::all(0), 1, cv::LINE_AA);
    cv::rotate(label, label, cv::ROTATE_90_COUNTERCLOCKWISE);
    label.copyTo(img(cv::Rect(5, top, 20, ph)));
    const cv::Scalar colors[] = { cv::Scalar(200, 80, 0), cv::Scalar(0, 140, 0), cv::Scalar(0, 0, 220),
                                  cv::Scalar(160, 0, 160), cv::Scalar(0, 140, 200), cv::Scalar(120, 120, 0) };
    for (size_t k = 0; k < methods.size(); k++)
    {
        const Curve& c = methods[k].curve;
        const cv::Scalar col = colors[k % 6];
        std::vector<cv::Point2d> pts = { cv::Point2d(0, 0) };
        for (size_t j = 0; j < c.fpr.size(); j++)
            pts.push_back(cv::Point2d(c.fpr[j], c.tpr[j]));
        if (c.fpr.size() == 1)
            cv::circle(img, toPx(c.fpr[0], c.tpr[0]), 6, col, 2, cv::LINE_AA);
        cv::polylines(img, clipped(pts), false, col, 2, cv::LINE_AA);
        const double t0 = tprAtFpr0(c);
        // TPR at FPR 0: a tick on the axis, offset per method so that equal values stay visible.
        const cv::Point at = toPx(0, t0) + cv::Point(-4 - 5 * (int)k, 0);
        cv::line(img, at - cv::Point(4, 0), at + cv::Point(4, 0), col, 3, cv::LINE_AA);
        const int y = top + 20 + 22 * (int)k;
        cv::line(img, cv::Point(W - right + 15, y), cv::Point(W - right + 40, y), col, 2, cv::LINE_AA);
        cv::putText(img, cv::format("%s (%.3f at FPR 0)", methods[k].name.c_str(), t0),
                    cv::Point(W - right + 45, y + 5), cv::FONT_HERSHEY_SIMPLEX, 0.42, cv::Scalar::all(0), 1,
                    cv::LINE_AA);
    }
    std::vector<cv::Point2d> hullPts;
    for (const cv::RocPoint& p : hull)
        hullPts.push_back(cv::Point2d(p.fpr, p.tpr));
    const std::vector<cv::Point> h = clipped(hullPts);
    for (size_t j = 0; j + 1 < h.size(); j++)
    {
        const cv::Point a = h[j], b = h[j + 1];
        const double len = cv::norm(b - a);
        for (double d = 0; d < len; d += 10)
            cv::line(img, a + (b - a) * (d / len), a + (b - a) * (std::min(d + 5, len) / len), cv::Scalar::all(0), 1,
                     cv::LINE_AA);
    }
    if (!hull.empty())
    {
        const int y = top + 20 + 22 * (int)methods.size();
        cv::line(img, cv::Point(W - right + 15, y), cv::Point(W - right + 40, y), cv::Scalar::all(0), 1);
        cv::putText(img, "ROC convex hull", cv::Point(W - right + 45, y + 5), cv::FONT_HERSHEY_SIMPLEX, 0.42,
                    cv::Scalar::all(0), 1, cv::LINE_AA);
    }
    writeImage(path, img);
}

bool parseMethods(const std::string& list, std::vector<std::string>& out)
{
    const char* known[] = { "lowe", "homography", "homography3d", "combined", "opencv_ransac", "opencv_magsac" };
    std::stringstream ss(list);
    std::string m;
    while (std::getline(ss, m, ','))
    {
        if (std::find(std::begin(known), std::end(known), m) == std::end(known))
        {
            std::cerr << "unknown method " << m << std::endl;
            return false;
        }
        out.push_back(m);
    }
    return !out.empty();
}

//! The command line, checked.
struct Options
{
    std::string dataset, outDir;
    int threads = -1, limit = 0, folds = 5, peerMinInliers = 10;
    double costRatio = 1, acceptFraction = -1, ambiguityRatio = -1, distinctiveness = -1;
    bool secondPlane = true;
    std::vector<std::string> methods;  // lowe first when it was not asked for: added_over_lowe compares with it
    bool wantCombined = false;
};

//! Reads the options; -1 to go on, else the exit code (help, or bad arguments).
int parseOptions(int argc, char** argv, Options& o)
{
    ArgvWithValues args;
    if (!args.parse(argc, argv, kKeys))
        return 1;
    cv::CommandLineParser parser(args.argc(), args.argv(), kKeys);
    parser.about("Evaluate recognition methods on a dataset (train.csv, test.csv) in one run.\n\n" +
                 std::string(kDefinitions));
    const int helpRc = helpExitCode(parser, { "dataset", "out" });
    if (helpRc >= 0)
        return helpRc;
    o.dataset = parser.get<std::string>("dataset");
    o.outDir = parser.get<std::string>("out");
    o.threads = parser.get<int>("threads");
    o.limit = parser.get<int>("limit");
    o.folds = parser.get<int>("folds");
    o.costRatio = parser.get<double>("cost-ratio");
    o.peerMinInliers = parser.get<int>("peer-min-inliers");
    o.acceptFraction = parser.get<double>("accept-fraction");
    o.ambiguityRatio = parser.get<double>("ambiguity-ratio");
    o.distinctiveness = parser.get<double>("distinctiveness");
    o.secondPlane = parser.get<int>("second-plane") != 0;
    if (!parser.check() || !parseMethods(parser.get<std::string>("methods"), o.methods) || !(o.costRatio > 0) ||
        o.folds < 2)
    {
        parser.printErrors();
        std::cerr << "bad arguments (see --help)" << std::endl;
        return 1;
    }
    o.wantCombined = std::count(o.methods.begin(), o.methods.end(), "combined") > 0;
    if (!std::count(o.methods.begin(), o.methods.end(), "lowe"))
        o.methods.insert(o.methods.begin(), "lowe");
    return -1;
}

//! train.csv and test.csv, with each test image's true label (and view, where given).
struct TestSet
{
    std::vector<CsvRow> train, test;
    std::vector<std::string> truth, truthView;
    bool hasView = false;
    int nTest = 0, nPos = 0, nNeg = 0;
};

TestSet readTestSet(const Options& o)
{
    TestSet t;
    t.train = readCsv(o.dataset + "/train.csv");
    t.test = readCsv(o.dataset + "/test.csv");
    if (o.limit > 0 && (size_t)o.limit < t.test.size())
        t.test.resize(o.limit);
    if (t.train.empty() || t.test.empty())
        CV_Error(cv::Error::StsBadArg, "train.csv and test.csv need at least one row each");
    t.nTest = (int)t.test.size();
    t.truth.resize(t.nTest);
    t.truthView.resize(t.nTest);
    for (int i = 0; i < t.nTest; i++)
    {
        t.truth[i] = t.test[i].count("label") ? t.test[i].at("label") : std::string();
        t.nPos += !t.truth[i].empty();
        if (t.test[i].count("view") && !t.test[i].at("view").empty())
        {
            t.truthView[i] = t.test[i].at("view");
            t.hasView = true;
        }
    }
    t.nNeg = t.nTest - t.nPos;
    std::cerr << o.dataset << ": " << t.train.size() << " views, " << t.nTest << " test images (" << t.nPos
              << " positive, " << t.nNeg << " negative)" << std::endl;
    return t;
}

//! What every method shares: the features of every image and the matches of every test image.
struct Prepared
{
    std::vector<Features> trainF, testF;
    std::vector<double> extractMs, matchMs;
    double trainMs = 0;  // HoughRecognizer::train() on the extracted features
    std::vector<std::vector<cv::DMatch> > matches;
};

//! Extracts every image's features, trains `rec` on the training views and matches the test images.
Prepared prepare(const Options& o, const TestSet& t, const cv::Ptr<cv::HoughRecognizer>& rec)
{
    Prepared p;
    const cv::Ptr<cv::ViewDatabase> db = rec->getDatabase();
    p.trainF.resize(t.train.size());
    p.testF.resize(t.nTest);
    p.extractMs.resize(t.train.size() + t.nTest);
    runParallel("training views", (int)t.train.size(), [&](int i) {
        const double t0 = nowMs();
        p.trainF[i] = extract(db, joinPath(o.dataset, t.train[i].at("image")));
        p.extractMs[i] = nowMs() - t0;
    });
    for (size_t i = 0; i < t.train.size(); i++)
        rec->addViewFeatures(p.trainF[i].keypoints, p.trainF[i].descriptors, t.train[i].at("label"), p.trainF[i].size);
    const double trainStart = nowMs();
    rec->train();
    p.trainMs = nowMs() - trainStart;
    runParallel("test images", t.nTest, [&](int i) {
        const double t0 = nowMs();
        p.testF[i] = extract(db, joinPath(o.dataset, t.test[i].at("image")));
        p.extractMs[t.train.size() + i] = nowMs() - t0;
    });
    p.matches.resize(t.nTest);
    p.matchMs.resize(t.nTest);
    runParallel("matching", t.nTest, [&](int i) {
        const double t0 = nowMs();
        db->match(p.testF[i].descriptors, p.matches[i]);
        p.matchMs[i] = nowMs() - t0;
    });
    return p;
}

//! The first (best) of a recognizer's detections, with what the outputs report of it.
Best bestDetection(const std::vector<cv::Detection>& dets)
{
    Best b;
    if (dets.empty())
        return b;
    const cv::Detection& d = dets[0];
    b.found = b.accepted = true;
    b.view = d.view;
    b.label = d.label;
    b.score = d.score;
    b.inliers = d.numInliers;
    b.inlierFraction = d.inlierFraction;
    b.support = d.support;
    b.lenientScore = d.lenientScore;
    b.h1Decision = d.decision;
    if (d.has3D)
    {
        b.twoPlaneDecision = d.geometry.decision;
        b.eq7 = d.geometry.consistencyError;
        b.sampson = d.geometry.sampsonError;
        b.parallax = d.geometry.parallax;
        b.relativeError = d.geometry.relativeError;
        b.parallaxPx = d.geometry.parallaxPx;
        b.inliers2 = (int)d.geometry.inliers2.size();
    }
    b.twoPlaneFlags = d.geometry.flags;
    b.secondSeeds = d.geometry.secondSeeds;
    return b;
}

/** Runs one method on every test image: a findHomography peer, or the recognizer (combined:
every candidate, its acceptance calibrated per fold into `combinedFolds`). */
MethodResult runMethod(const std::string& name, const Options& o, const TestSet& t, const Prepared& p,
                       const cv::Ptr<cv::HoughRecognizer>& rec, std::vector<Fold>& combinedFolds)
{
    MethodResult r;
    r.name = name;
    r.best.resize(t.nTest);
    std::vector<double> ms(t.nTest);
    if (name.rfind("opencv_", 0) == 0)
    {
        const int method = name == "opencv_ransac" ? cv::RANSAC : cv::USAC_MAGSAC;
        // findHomography seeds through the global RNG: one image at a time keeps it repeatable.
        for (int i = 0; i < t.nTest; i++)
        {
            const double t0 = nowMs();
            r.best[i] = peerBest(method, p.testF[i], p.matches[i], rec->getDatabase(), o.peerMinInliers);
            ms[i] = nowMs() - t0;
            if ((i + 1) % std::max(1, t.nTest / 10) == 0 || i + 1 == t.nTest)
                std::cerr << "  " << name << ": " << i + 1 << "/" << t.nTest << std::endl;
        }
    }
    else
    {
        rec->setMethod(name == "lowe"           ? cv::RECOG3D_LOWE
                       : name == "homography"   ? cv::RECOG3D_HOMOGRAPHY
                       : name == "homography3d" ? cv::RECOG3D_HOMOGRAPHY_3D
                                                : cv::RECOG3D_COMBINED);
        rec->setOperatingThreshold(-DBL_MAX);  // combined: every candidate; accepted by the folds below
        runParallel(name, t.nTest, [&](int i) {
            const double t0 = nowMs();
            std::vector<cv::Detection> dets;
            rec->recognizeMatches(p.testF[i].keypoints, p.matches[i], p.testF[i].size, dets);
            ms[i] = nowMs() - t0;
            if (!dets.empty())
                r.best[i] = bestDetection(dets);
        });
        if (name == "combined")
            combinedFolds = crossCalibrate(rec, r.best, t.truth, o.folds, o.costRatio);
    }
    double sum = 0;
    for (double v : ms)
        sum += v;
    r.verifyMs = sum / t.nTest;
    r.curve = rocCurve(r.best, t.truth, t.nPos, t.nNeg);
    return r;
}

//! One detections.csv row per test image for method r; returns the positives whose training view is right.
int writeDetections(std::ofstream& det, const MethodResult& r, const TestSet& t)
{
    int viewCorrect = 0;
    for (int i = 0; i < t.nTest; i++)
    {
        const Best& b = r.best[i];
        const std::string& truth = t.truth[i];
        const bool acc = b.found && b.accepted;
        if (acc && !truth.empty() && b.label == truth)
            viewCorrect += b.view >= 0 && t.train[b.view].at("image") == t.truthView[i];
        det << csvField(t.test[i].at("image")) << "," << csvField(truth) << "," << r.name << ","
            << csvField(b.found ? b.label : "") << "," << (b.found ? std::to_string(b.view) : "") << ","
            << (b.found ? jsonNumber(b.score) : "") << "," << (b.found ? std::to_string(b.inliers) : "") << ","
            << (b.found && b.inlierFraction >= 0 ? jsonNumber(b.inlierFraction) : "") << ","
            << (b.twoPlaneDecision == cv::TWO_PLANE_CONSISTENT ? 1 : 0) << "," << (acc ? 1 : 0) << ","
            << (truth.empty() ? (acc ? 0 : 1) : (acc && b.label == truth ? 1 : 0)) << ","
            << (b.found ? std::to_string(b.support) : "") << "," << (b.found ? jsonNumber(b.lenientScore) : "")
            << "," << (b.h1Decision >= 0 ? std::to_string(b.h1Decision) : "") << ","
            << (b.found && b.inlierFraction > 0 ? std::to_string(cvRound(b.inliers / b.inlierFraction)) : "")
            << "," << (b.found ? std::to_string(b.secondSeeds) : "") << ","
            << (b.twoPlaneDecision >= 0 ? std::to_string(b.twoPlaneDecision) : "") << ","
            << (b.found ? std::to_string(b.twoPlaneFlags) : "") << ","
            << (b.twoPlaneDecision >= 0 ? std::to_string(b.inliers2) : "") << ","
            << (b.eq7 >= 0 ? jsonNumber(b.eq7) : "") << ","
            << (b.sampson >= 0 ? jsonNumber(b.sampson) : "") << ","
            << (b.parallax >= 0 ? jsonNumber(b.parallax) : "") << ","
            << (b.relativeError >= 0 ? jsonNumber(b.relativeError) : "") << ","
            << (b.parallaxPx >= 0 ? jsonNumber(b.parallaxPx) : "") << "\n";
    }
    return viewCorrect;
}

//! summary.json's combined_calibration entry (and the same on stdout).
void writeCalibration(std::ostream& js, const std::vector<Fold>& folds, double costRatio)
{
    js << "  \"combined_calibration\": {\"cost_ratio\": " << jsonNumber(costRatio) << ", \"folds\": [";
    std::cout << "combined: operating threshold per fold, calibrated on the other folds (cost ratio " << costRatio
              << "):" << std::endl;
    for (size_t f = 0; f < folds.size(); f++)
    {
        const cv::RocOperatingPoint& op = folds[f].op;
        js << (f ? ", " : "") << "{\"images\": " << folds[f].images << ", \"threshold\": " << jsonNumber(op.first.threshold)
           << ", \"expected_fpr\": " << jsonNumber(op.fpr) << ", \"expected_tpr\": " << jsonNumber(op.tpr) << "}";
        std::cout << "  fold " << f << ": " << folds[f].images << " images, threshold " << op.first.threshold
                  << " (on the others: FPR " << op.fpr << ", TPR " << op.tpr << ")" << std::endl;
    }
    js << "]},\n";
}

/** Writes roc.csv, detections.csv, summary.json and roc.png, and the summary table on stdout;
`results` holds lowe (added_over_lowe compares every method with it). */
void writeOutputs(const Options& o, const TestSet& t, const Prepared& p, const std::vector<MethodResult>& results,
                  const std::vector<Fold>& combinedFolds)
{
    // The ROC convex hull of every method's curve: what mixing them could reach.
    cv::Ptr<cv::RocConvexHull> hull = cv::RocConvexHull::create();
    for (const MethodResult& r : results)
        hull->addCurve(r.name, r.curve.fpr, r.curve.tpr, r.curve.threshold);
    const MethodResult& lowe = *std::find_if(results.begin(), results.end(),
                                             [](const MethodResult& r) { return r.name == "lowe"; });
    const std::vector<char> loweAtFpr0 = correctAbove(lowe.best, t.truth, thresholdAtFpr0(lowe.curve));

    double extractSum = 0, matchSum = 0;
    for (double v : p.extractMs)
        extractSum += v;
    for (double v : p.matchMs)
        matchSum += v;
    std::ofstream roc(o.outDir + "/roc.csv");
    roc << "method,threshold,fpr,tpr,mir\n";
    std::ofstream det(o.outDir + "/detections.csv");
    det << "image,label,method,detected_label,view,score,inliers,inlier_fraction,verified_3d,accepted,correct,"
           "support,lenient_score,h1_decision,visible,second_seeds,two_plane_decision,two_plane_flags,inliers2,"
           "eq7_error,sampson_px,parallax,relative_error,parallax_px\n";
    std::ostringstream js;
    js << "{\n  \"dataset\": " << jsonString(o.dataset) << ",\n  \"n_train\": " << t.train.size()
       << ",\n  \"n_test\": " << t.nTest << ",\n  \"n_positive\": " << t.nPos << ",\n  \"n_negative\": " << t.nNeg
       << ",\n  \"threads\": " << cv::getNumThreads() << ",\n  \"timing\": {\"extract_ms_per_image\": "
       << jsonNumber(extractSum / p.extractMs.size()) << ", \"match_ms_per_query\": " << jsonNumber(matchSum / t.nTest)
       << ", \"train_ms\": " << jsonNumber(p.trainMs) << "},\n";
    if (o.wantCombined)
        writeCalibration(js, combinedFolds, o.costRatio);
    js << "  \"methods\": {";
    std::cout << std::left << std::setw(15) << "method" << std::setw(13) << "tpr@fpr0" << std::setw(8) << "auc"
              << std::setw(11) << "product" << std::setw(10) << "fpr_def" << std::setw(10) << "tpr_def"
              << std::setw(11) << "verify_ms" << "added_over_lowe" << std::endl;
    for (size_t k = 0; k < results.size(); k++)
    {
        const MethodResult& r = results[k];
        const Outcome atDefault = countAt(r.best, t.truth, -DBL_MAX, true);
        const int viewCorrect = writeDetections(det, r, t);
        for (size_t j = 0; j < r.curve.fpr.size(); j++)
            roc << r.name << "," << r.curve.threshold[j] << "," << r.curve.fpr[j] << "," << r.curve.tpr[j] << ","
                << r.curve.mir[j] << "\n";
        const double t0 = tprAtFpr0(r.curve);
        const double area = auc(r.curve);
        // What the method adds over lowe at FPR = 0, and how much of it the strict verdict alone carries.
        const std::vector<char> atFpr0 = correctAbove(r.best, t.truth, thresholdAtFpr0(r.curve));
        int added = 0, addedStrictOnly = 0;
        for (int i = 0; i < t.nTest; i++)
            if (atFpr0[i] && !loweAtFpr0[i])
            {
                added++;
                addedStrictOnly += r.best[i].support == cv::DETECTION_STRICT;
            }
        // Product accuracy is the TPR at the default acceptance.
        const double pa = t.nPos ? (double)atDefault.tp / t.nPos : std::nan("");
        const double va = t.hasView && t.nPos ? (double)viewCorrect / t.nPos : std::nan("");
        const double fd = t.nNeg ? (double)atDefault.fp / t.nNeg : std::nan(""), td = pa;
        js << (k ? ",\n" : "\n") << "    " << jsonString(r.name) << ": {\"tpr_at_fpr0\": " << jsonNumber(t0)
           << ", \"auc\": " << jsonNumber(area) << ", \"product_accuracy\": " << jsonNumber(pa)
           << ", \"view_accuracy\": " << jsonNumber(va) << ", \"fpr_at_default\": " << jsonNumber(fd)
           << ", \"tpr_at_default\": " << jsonNumber(td) << ", \"verify_ms_per_query\": " << jsonNumber(r.verifyMs)
           << ", \"added_over_lowe\": " << added << ", \"added_strict_only\": " << addedStrictOnly << "}";
        std::cout << std::left << std::setw(15) << r.name << std::setw(13) << t0 << std::setw(8)
                  << (std::isfinite(area) ? cv::format("%.3f", area) : std::string("-")) << std::setw(11) << pa
                  << std::setw(10) << fd << std::setw(10) << td << std::setw(11) << r.verifyMs << added << std::endl;
    }
    js << "\n  }\n}\n";
    closeWritten(roc, o.outDir + "/roc.csv");
    closeWritten(det, o.outDir + "/detections.csv");
    writeTextFile(o.outDir + "/summary.json", js.str());
    drawRoc(results, hull->hull(), o.outDir + "/roc.png");
    std::cout << "extract " << extractSum / p.extractMs.size() << " ms/image, train " << p.trainMs << " ms, match "
              << matchSum / t.nTest << " ms/query; wrote " << o.outDir
              << "/{summary.json,roc.csv,detections.csv,roc.png}" << std::endl;
}

} // namespace

int main(int argc, char** argv)
{
    Options o;
    const int rc = parseOptions(argc, argv, o);
    if (rc >= 0)
        return rc;
    if (o.threads >= 0)
        cv::setNumThreads(o.threads);
    if (!cv::utils::fs::createDirectories(o.outDir))
    {
        std::cerr << "error: cannot create the folder " << o.outDir << std::endl;
        return 1;
    }
    try
    {
        const TestSet t = readTestSet(o);
        cv::Ptr<cv::HoughRecognizer> rec = cv::HoughRecognizer::create();
        if (o.acceptFraction >= 0)
            rec->getHomographyVerifier()->setAcceptFraction(o.acceptFraction);
        if (o.ambiguityRatio >= 0)
            rec->setAmbiguityRatio(o.ambiguityRatio);
        if (o.distinctiveness >= 0)
            rec->getDatabase()->setDistinctiveness(o.distinctiveness);
        if (!o.secondPlane)
        {
            rec->getTwoPlane()->setMaxSecondClusters(0);
            rec->getTwoPlane()->setRobustSecondSeed(false);
        }
        const Prepared p = prepare(o, t, rec);
        std::vector<MethodResult> results;
        std::vector<Fold> combinedFolds;
        for (const std::string& name : o.methods)
            results.push_back(runMethod(name, o, t, p, rec, combinedFolds));
        writeOutputs(o, t, p, results, combinedFolds);
    }
    catch (const cv::Exception& e)
    {
        std::cerr << "error: " << e.what() << std::endl;
        return 1;
    }
    return 0;
}
