// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The recognizer only composes: matching (ViewDatabase), voting (SimilarityHough)
// and one verifier per cluster in vote order. Per query it keeps, for each view,
// a "live" pool of matches not yet consumed by a detection, and marks every match
// that some verified transform already explained, so that the up to 16
// overlapping bins of one object are not verified again and again.
#include "precomp.hpp"
#include "geometry.hpp"
#include "persistence.hpp"
#include "descriptor_index.hpp"

#include <opencv2/core/utils/logger.hpp>

#include <cerrno>
#include <cstdio>
#include <cstring>
#include <map>

namespace cv {
namespace {

using namespace recog3d;

// 2: RECOG3D_COMBINED and its operating threshold. 3: per-view intrinsics. 4: the ambiguity ratio.
// 5: the operating classifier and the calibrated probabilities.
const int kRecognizerFormatVersion = 5;

// Names of the CombinedClassifier values, in their order: the hull's points and the model file use them.
const char* const kClassifierNames[COMBINED_NUM_CLASSIFIERS] = { "tiered", "lowe", "h1_inliers", "h1_accepted",
                                                                 "strict" };
// The object-level ratio test compares two detections whose outlines share this much of the
// smaller one's area.
const double kAmbiguityOverlap = 0.2;

// Further clusters of the same view offered to the two-plane search, per H1.
const int kCandidatesPerSecondCluster = 4;

// A detection whose inliers land within this many pixels of an earlier detection's
// pose (for at least half of them) is a duplicate of it.
const double kDuplicateDistance = 10.;

/** What one query has used up so far. A match moves one way: free -> explained -> consumed.
- consumed: part of a reported detection (its inliers, a consistent second plane's inliers,
  or the leftovers of a duplicate of it). It leaves every later pool, so a second instance
  of the object can only be found in other matches.
- explained: an inlier of some verified transform, reported or not. A cluster whose fresh
  matches are mostly explained is one of the overlapping bins of something already tried,
  and is skipped.
- live: per view, the pool the verifiers see, that is the view's matches not consumed,
  rebuilt lazily after a change (livePoolBuilt); verifiers index it, liveGlobal and
  globalToLive translate between its indices and the query's.
- settled: per view, the clusters verified against the current pool whose outcome depended
  on their seed and that pool alone (no detection, no two-plane search): a later cluster
  with exactly the same matches would repeat it. Cleared whenever the pool changes. */
struct QueryState
{
    const std::vector<DMatch>& matches;           // the query's
    std::vector<std::vector<int> > byView;        // per view: its match indices
    std::vector<std::vector<DMatch> > live;       // per view: pool without consumed matches
    std::vector<std::vector<int> > liveGlobal;    // per view: live index -> match index
    std::vector<int> globalToLive;                // match index -> live index in its view, or -1
    std::vector<char> livePoolBuilt;              // per view: live is up to date
    std::vector<char> consumed, explained;        // per match
    std::vector<std::vector<int> > settled;       // per view: cluster indices

    QueryState(const std::vector<DMatch>& queryMatches, int nViews)
        : matches(queryMatches), byView(nViews), live(nViews), liveGlobal(nViews), globalToLive(matches.size(), -1),
          livePoolBuilt(nViews, 0), consumed(matches.size(), 0), explained(matches.size(), 0), settled(nViews)
    {
        for (size_t i = 0; i < matches.size(); i++)
            byView[matches[i].imgIdx].push_back((int)i);
    }

    /** Whether cluster c is worth verifying: enough matches not consumed, most of them not
    explained yet, and not exactly the matches of a settled cluster of its view (whose
    outcome it would repeat). */
    bool worthVerifying(const std::vector<HoughCluster>& clusters, int c, int minVotes) const
    {
        const HoughCluster& cl = clusters[c];
        int fresh = 0, known = 0;
        for (int i : cl.matches)
            if (!consumed[i])
            {
                fresh++;
                known += explained[i];
            }
        if (fresh < minVotes || 2 * known >= fresh)
            return false;
        return std::none_of(settled[cl.view].begin(), settled[cl.view].end(),
                            [&](int c0) { return clusters[c0].matches == cl.matches; });
    }

    //! Rebuilds view v's live pool when a consumption changed it.
    void buildPool(int v)
    {
        if (livePoolBuilt[v])
            return;
        live[v].clear();
        liveGlobal[v].clear();
        for (int i : byView[v])
        {
            globalToLive[i] = -1;
            if (consumed[i])
                continue;
            globalToLive[i] = (int)live[v].size();
            live[v].push_back(matches[i]);
            liveGlobal[v].push_back(i);
        }
        livePoolBuilt[v] = 1;
    }

    //! Match indices of the query -> indices into their view's live pool (consumed ones dropped).
    std::vector<int> toLive(const std::vector<int>& global) const
    {
        std::vector<int> out;
        out.reserve(global.size());
        for (int i : global)
            if (!consumed[i] && globalToLive[i] >= 0)
                out.push_back(globalToLive[i]);
        return out;
    }

    //! Marks the live matches `idx` of view v as explained.
    void explain(int v, const std::vector<int>& idx)
    {
        for (int i : idx)
            explained[liveGlobal[v][i]] = 1;
    }

    //! Marks the live matches `idx` of view v as consumed.
    void consume(int v, const std::vector<int>& idx)
    {
        for (int i : idx)
            consumed[liveGlobal[v][i]] = 1;
    }
    //! Consumed matches leave view v's pool: it is rebuilt, and its settled clusters no longer hold.
    void poolChanged(int v)
    {
        livePoolBuilt[v] = 0;
        settled[v].clear();
    }
};

//! One cluster's verification with the current method.
struct ClusterOutcome
{
    Verification ver;               // the reported transform: H1, or the affinity (RECOG3D_LOWE, or H1 rejected)
    std::vector<int> alsoExplained; // inliers of the other verification (RECOG3D_COMBINED's affinity)
    bool detected = false;
    bool searchedSecondPlane = false;
    TwoPlaneResult geometry;
    double lenientScore = 0;
    int support = 0;
    int h1Decision = VERIFY_REJECT; // H1's own decision (reject when not fitted: RECOG3D_LOWE)
    int h1Inliers = 0;
};

//! COMBINED_TIERED's score: strict candidates above lenient-only ones, each tier by Lowe's log-odds.
double combinedScore(double lenientScore, bool strict)
{
    const double L = std::max(lenientScore, 0.);
    return L / (1. + L) + (strict ? 1. : 0.);
}

//! Every CombinedClassifier's score of a RECOG3D_COMBINED candidate (NaN: not reported by it).
std::vector<double> classifierScoresOf(const ClusterOutcome& out)
{
    const double none = std::numeric_limits<double>::quiet_NaN();
    const bool strict = (out.support & DETECTION_STRICT) != 0;
    std::vector<double> scores(COMBINED_NUM_CLASSIFIERS, none);
    scores[COMBINED_TIERED] = combinedScore(out.lenientScore, strict);
    scores[COMBINED_LOWE] = out.lenientScore;
    if (out.h1Decision != VERIFY_REJECT)
        scores[COMBINED_H1_INLIERS] = out.h1Inliers;
    if (out.h1Decision == VERIFY_ACCEPT)
        scores[COMBINED_H1_ACCEPTED] = 1.;
    if (strict)
        scores[COMBINED_STRICT] = 1.;
    return scores;
}

//! A detection's score under `classifier` (NaN: not reported); see applyOperatingPoint() in the header.
double classifierScore(const Detection& d, int classifier)
{
    if (d.classifierScores.empty())
    {
        CV_Check(d.score, !cvIsNaN(d.score), "a detection's score is NaN");
        return classifier == COMBINED_TIERED ? d.score : std::numeric_limits<double>::quiet_NaN();
    }
    CV_CheckEQ((int)d.classifierScores.size(), (int)COMBINED_NUM_CLASSIFIERS,
               "a detection's classifierScores must hold one score per CombinedClassifier");
    return d.classifierScores[classifier];
}

/** RECOG3D_COMBINED's decision rule: a classifier, a threshold on its score, and the calibrated
probability of a right label as a function of that score (knots of a piecewise linear,
non-decreasing function; none: uncalibrated). */
struct OperatingPoint
{
    int classifier = COMBINED_TIERED;
    double threshold = 0.;
    std::vector<double> probabilityScores, probabilities;

    double probability(double score) const
    {
        if (probabilityScores.empty())
            return -1.;
        const std::vector<double>::const_iterator hi =
            std::lower_bound(probabilityScores.begin(), probabilityScores.end(), score);
        if (hi == probabilityScores.begin())
            return probabilities.front();
        if (hi == probabilityScores.end())
            return probabilities.back();
        const size_t k = hi - probabilityScores.begin();
        const double u = (score - probabilityScores[k - 1]) / (probabilityScores[k] - probabilityScores[k - 1]);
        return probabilities[k - 1] + u * (probabilities[k] - probabilities[k - 1]);
    }
};

/** Isotonic regression of the outcomes (1: right) on the scores by pooling adjacent violators; the
knots are each pooled block's mean score and its share of right outcomes, scores ascending. Equal
scores start as one block: the fit is a function of the score. */
void fitIsotonic(std::vector<std::pair<double, double> > scoredOutcomes, std::vector<double>& knotScores,
                 std::vector<double>& knotValues)
{
    std::sort(scoredOutcomes.begin(), scoredOutcomes.end());
    struct Block
    {
        double scoreSum, outcomeSum;
        int n;
    };
    std::vector<Block> blocks;
    for (size_t i = 0; i < scoredOutcomes.size();)
    {
        Block b = { 0., 0., 0 };
        const double score = scoredOutcomes[i].first;
        for (; i < scoredOutcomes.size() && scoredOutcomes[i].first == score; i++)
            b = { b.scoreSum + score, b.outcomeSum + scoredOutcomes[i].second, b.n + 1 };
        blocks.push_back(b);
        // Pool while the last block's share is not above the one before it.
        while (blocks.size() >= 2 && blocks[blocks.size() - 2].outcomeSum * blocks.back().n >=
                                         blocks.back().outcomeSum * blocks[blocks.size() - 2].n)
        {
            const Block last = blocks.back();
            blocks.pop_back();
            blocks.back() = { blocks.back().scoreSum + last.scoreSum, blocks.back().outcomeSum + last.outcomeSum,
                              blocks.back().n + last.n };
        }
    }
    knotScores.clear();
    knotValues.clear();
    for (const Block& b : blocks)
    {
        knotScores.push_back(b.scoreSum / b.n);
        knotValues.push_back(b.outcomeSum / b.n);
    }
}

//! What a report is, against the image's true label.
enum ReportKind
{
    REPORT_NONE, REPORT_RIGHT, REPORT_ON_NEGATIVE, REPORT_WRONG_LABEL
};

ReportKind reportKind(const String& reported, const String& label)
{
    if (reported.empty())
        return REPORT_NONE;
    if (label.empty())
        return REPORT_ON_NEGATIVE;
    return reported == label ? REPORT_RIGHT : REPORT_WRONG_LABEL;
}

//! The rates of RecognitionRates' counts.
void setRates(RecognitionRates& r)
{
    r.tpr = r.positives ? (double)r.truePositives / r.positives : 0.;
    r.fpr = r.negatives ? (double)r.falsePositives / r.negatives : 0.;
    r.wrongLabelRate = r.positives ? (double)r.wrongLabels / r.positives : 0.;
}

class HoughRecognizerImpl CV_FINAL : public HoughRecognizer
{
public:
    HoughRecognizerImpl(const Ptr<Feature2D>& features, const Ptr<DescriptorMatcher>& matcher)
        : db_(ViewDatabase::create(features, matcher)), hough_(SimilarityHough::create()),
          affine_(AffineHoughVerifier::create()), homography_(HomographyHoughVerifier::create()),
          twoPlane_(TwoPlaneEpipolarConsistency::create()), method_(RECOG3D_COMBINED), maxClusters_(200),
          hasK_(false)
    {
        affine_->setHough(hough_);  // Lowe's tolerances are half of the bins its clusters come from
    }

    int addView(InputArray image, const String& label) CV_OVERRIDE { return db_->addView(image, label); }
    int addViewFeatures(const std::vector<KeyPoint>& keypoints, InputArray descriptors, const String& label,
                        Size imageSize) CV_OVERRIDE
    {
        return db_->addViewFeatures(keypoints, descriptors, label, imageSize);
    }
    void train() CV_OVERRIDE { db_->train(); }
    bool empty() const CV_OVERRIDE { return db_->empty(); }

    void recognize(InputArray image, std::vector<Detection>& detections) const CV_OVERRIDE
    {
        {
            const std::shared_lock<ViewsMutex> lock = lockForQuery(*db_);
            checkTrained();  // before the extraction
        }
        std::vector<KeyPoint> kps;
        Mat desc;
        db_->detectAndCompute(image, kps, desc);
        recognizeFeatures(kps, desc, image.size(), detections);
    }

    // A query holds lockForQuery() from its matching to its last detection: views added,
    // removed or trained meanwhile wait, so it sees the database before or after them.
    void recognizeFeatures(const std::vector<KeyPoint>& keypoints, InputArray descriptors, Size imageSize,
                           std::vector<Detection>& detections) const CV_OVERRIDE
    {
        const std::shared_lock<ViewsMutex> lock = lockForQuery(*db_);
        checkTrained();
        std::vector<DMatch> matches;
        matchQuery(keypoints, descriptors, matches);
        recognizeWith(method_, operating_, keypoints, matches, imageSize, detections);
    }

    void recognizeMatches(const std::vector<KeyPoint>& keypoints, const std::vector<DMatch>& matches, Size imageSize,
                          std::vector<Detection>& detections) const CV_OVERRIDE
    {
        const std::shared_lock<ViewsMutex> lock = lockForQuery(*db_);
        checkTrained();
        recognizeWith(method_, operating_, keypoints, matches, imageSize, detections);
    }

    RECOG3D_PARAMETER(int, Method, method_, value >= RECOG3D_LOWE && value <= RECOG3D_COMBINED,
                      "method must be RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_HOMOGRAPHY_3D or RECOG3D_COMBINED")
    int getOperatingClassifier() const CV_OVERRIDE { return operating_.classifier; }
    void setOperatingClassifier(int classifier) CV_OVERRIDE
    {
        checkClassifier(classifier);
        if (classifier == operating_.classifier)
            return;
        operating_.classifier = classifier;
        operating_.probabilityScores.clear();
        operating_.probabilities.clear();
    }
    double getOperatingThreshold() const CV_OVERRIDE { return operating_.threshold; }
    void setOperatingThreshold(double threshold) CV_OVERRIDE
    {
        CV_Check(threshold, !cvIsNaN(threshold), "the operating threshold must not be NaN");
        operating_.threshold = threshold;
    }

    void applyOperatingPoint(std::vector<Detection>& candidates) const CV_OVERRIDE
    {
        applyOperatingPoint(operating_, candidates);
    }

    RocOperatingPoint calibrateCandidates(const std::vector<std::vector<Detection> >& candidates,
                                          const std::vector<String>& labels, double costRatio) CV_OVERRIDE
    {
        OperatingPoint chosen;
        const RocOperatingPoint op = chooseOperatingPoint(candidates, labels, costRatio, chosen);
        operating_ = chosen;
        return op;
    }

    RocOperatingPoint calibrateDetections(const std::vector<Detection>& best, const std::vector<String>& labels,
                                          double costRatio) CV_OVERRIDE
    {
        std::vector<std::vector<Detection> > candidates(best.size());
        for (size_t i = 0; i < best.size(); i++)
            if (best[i].view >= 0)
                candidates[i].push_back(best[i]);
        return calibrateCandidates(candidates, labels, costRatio);
    }

    RocOperatingPoint calibrate(InputArrayOfArrays images, const std::vector<String>& labels,
                                double costRatio) CV_OVERRIDE
    {
        checkTrained();
        std::vector<Mat> imgs;
        images.getMatVector(imgs);
        CV_CheckEQ(imgs.size(), labels.size(), "one label per calibration image is required");
        // Every candidate of the combined method, whatever the method in use and the operating point.
        OperatingPoint everyCandidate;
        everyCandidate.threshold = -DBL_MAX;
        std::vector<std::vector<Detection> > candidates(imgs.size());
        parallel_for_(Range(0, (int)imgs.size()), [&](const Range& r) {
            for (int i = r.start; i < r.end; i++)
            {
                std::vector<KeyPoint> kps;
                Mat desc;
                std::vector<DMatch> matches;
                db_->detectAndCompute(imgs[i], kps, desc);
                const std::shared_lock<ViewsMutex> lock = lockForQuery(*db_);
                matchQuery(kps, desc, matches);
                recognizeWith(RECOG3D_COMBINED, everyCandidate, kps, matches, imgs[i].size(), candidates[i]);
            }
        });
        return calibrateCandidates(candidates, labels, costRatio);
    }
    RECOG3D_PARAMETER(double, AmbiguityRatio, ambiguityRatio_, value >= 0 && value <= 1,
                      "ambiguityRatio must be 0 (off) or in (0, 1]")
    RECOG3D_PARAMETER(int, MaxClusters, maxClusters_, value >= 1, "maxClusters must be at least 1")
    void setIntrinsics(const Matx33d& K) CV_OVERRIDE
    {
        checkIntrinsics(K);
        K_ = K;
        hasK_ = true;
    }
    void setViewIntrinsics(int view, const Matx33d& K) CV_OVERRIDE
    {
        CV_Check(view, view >= 0 && view < db_->getNumViews(), "view index out of range");
        checkIntrinsics(K);
        viewK_[view] = K;
    }

    Ptr<ViewDatabase> getDatabase() const CV_OVERRIDE { return db_; }
    Ptr<SimilarityHough> getHough() const CV_OVERRIDE { return hough_; }
    Ptr<AffineHoughVerifier> getAffineVerifier() const CV_OVERRIDE { return affine_; }
    Ptr<HomographyHoughVerifier> getHomographyVerifier() const CV_OVERRIDE { return homography_; }
    Ptr<TwoPlaneEpipolarConsistency> getTwoPlane() const CV_OVERRIDE { return twoPlane_; }

    void write(FileStorage& fs) const CV_OVERRIDE { writeModel(fs, String(), String()); }

    //! write(), with the views' features and the kd-tree's trees or a FAISS index in the data file
    //! `dataPath` (named `dataName` in the model); see save().
    void writeModel(FileStorage& fs, const String& dataPath, const String& dataName) const
    {
        writeFormatHeader(fs, getDefaultName(), kRecognizerFormatVersion);
        fs << "method" << method_ << "maxClusters" << maxClusters_ << "operatingThreshold" << operating_.threshold
           << "operatingClassifier" << kClassifierNames[operating_.classifier] << "probabilityScores"
           << operating_.probabilityScores << "probabilities" << operating_.probabilities << "ambiguityRatio"
           << ambiguityRatio_ << "hasIntrinsics" << (int)hasK_;
        writeMatx(fs, "intrinsics", K_);
        fs << "viewIntrinsics" << "[";
        for (const std::pair<const int, Matx33d>& vk : viewK_)
        {
            fs << "{" << "view" << vk.first;
            writeMatx(fs, "K", vk.second);
            fs << "}";
        }
        fs << "]";
        writeChild(fs, "hough", hough_);
        writeChild(fs, "affine", affine_);
        writeChild(fs, "homography", homography_);
        writeChild(fs, "twoPlane", twoPlane_);
        fs << "database" << "{";
        writeDatabase(*db_, fs, dataPath, dataName);
        fs << "}";
    }

    //! Validates the whole node (the children on fresh instances) before anything changes: on a
    //! throw the recognizer is as it was, unless training the read database fails.
    void read(const FileNode& fn) CV_OVERRIDE { readModel(fn, String(), false); }

    //! read(), with the database's data file resolved against `modelDir` and its index mapped or not; see load().
    void readModel(const FileNode& fn, const String& modelDir, bool mapIndex)
    {
        checkFormatHeader(fn, getDefaultName(), kRecognizerFormatVersion);
        const OperatingPoint operating = readOperatingPoint(fn);
        const int hasK = readOr(fn, "hasIntrinsics", 0);
        const Matx33d K = readOr(fn, "intrinsics", Matx33d::eye());
        HoughRecognizerImpl check{ Ptr<Feature2D>(), Ptr<DescriptorMatcher>() };
        check.setMethod(readOr(fn, "method", method_));
        check.setMaxClusters(readOr(fn, "maxClusters", maxClusters_));
        check.setAmbiguityRatio(readOr(fn, "ambiguityRatio", 0.));  // formats 1-3: no ratio test
        if (hasK)
            checkIntrinsics(K);
        const FileNode dbNode = fn["database"];
        if (dbNode.empty())
            CV_Error(Error::StsParseError, "HoughRecognizer::read: no 'database' node");
        const std::map<int, Matx33d> viewK = readViewIntrinsics(fn, (int)dbNode["views"].size());
        readChild(fn, "hough", check.hough_);
        readChild(fn, "affine", check.affine_);
        readChild(fn, "homography", check.homography_);
        readChild(fn, "twoPlane", check.twoPlane_);
        readDatabase(*db_, dbNode, modelDir, mapIndex);
        if (!db_->isTrained())  // a stored FAISS index is read trained
            db_->train();
        // Validated above: these cannot throw.
        readChild(fn, "hough", hough_);
        readChild(fn, "affine", affine_);
        readChild(fn, "homography", homography_);
        readChild(fn, "twoPlane", twoPlane_);
        method_ = check.method_;
        maxClusters_ = check.maxClusters_;
        operating_ = operating;
        ambiguityRatio_ = check.ambiguityRatio_;
        hasK_ = hasK != 0;
        K_ = hasK_ ? K : Matx33d();
        viewK_ = viewK;
    }

private:
    //! recognizeMatches() with a given method and (RECOG3D_COMBINED) operating point.
    void recognizeWith(int method, const OperatingPoint& operating, const std::vector<KeyPoint>& keypoints,
                       const std::vector<DMatch>& matches, Size imageSize, std::vector<Detection>& detections) const
    {
        detections.clear();
        const std::vector<std::vector<KeyPoint> >& viewKps = db_->viewKeypoints();
        std::vector<HoughCluster> clusters;
        hough_->cluster(keypoints, matches, viewKps, db_->viewSizes(), clusters);
        if (clusters.empty())
            return;
        QueryState st(matches, db_->getNumViews());
        size_t totalFeatures = 0;
        for (const std::vector<KeyPoint>& k : viewKps)
            totalFeatures += k.size();
        // A query keypoint matches up to this many views: a false match lands in a view that many
        // times as often.
        const double labels = db_->getLabelsPerKeypoint();
        const int nClusters = std::min((int)clusters.size(), maxClusters_);
        for (int c = 0; c < nClusters; c++)
        {
            if (!st.worthVerifying(clusters, c, hough_->getMinVotes()))
                continue;
            const int v = clusters[c].view;
            st.buildPool(v);
            const double share = totalFeatures ? std::min(1., labels * (double)viewKps[v].size() / totalFeatures) : 1.;
            const ClusterOutcome out = verifyCluster(method, clusters, c, st, keypoints, st.toLive(clusters[c].matches),
                                                     imageSize, share);
            st.explain(v, out.ver.inliers);
            st.explain(v, out.alsoExplained);
            if (!out.detected)
            {
                if (!out.searchedSecondPlane)
                    st.settled[v].push_back(c);
                continue;
            }
            Detection det;
            if (takeDetection(method, v, out, keypoints, detections, st, det))
                detections.push_back(det);
        }
        std::stable_sort(detections.begin(), detections.end(),
                         [](const Detection& a, const Detection& b) { return a.score > b.score; });
        dropAmbiguous(detections);
        if (method == RECOG3D_COMBINED)
            applyOperatingPoint(operating, detections);
    }

    //! applyOperatingPoint() of the header, at a given operating point.
    static void applyOperatingPoint(const OperatingPoint& operating, std::vector<Detection>& candidates)
    {
        size_t kept = 0;
        for (size_t k = 0; k < candidates.size(); k++)
        {
            const double s = classifierScore(candidates[k], operating.classifier);
            if (cvIsNaN(s) || s < operating.threshold)
                continue;
            Detection& d = candidates[kept++];
            if (kept - 1 != k)
                d = std::move(candidates[k]);
            d.score = s;
            d.probability = operating.probability(s);
        }
        candidates.resize(kept);
        std::stable_sort(candidates.begin(), candidates.end(),
                         [](const Detection& a, const Detection& b) { return a.score > b.score; });
    }

    /** The object-level ratio test (setAmbiguityRatio()): drops, keeping the order, each
    detection that an overlapping detection of another label matches within the ratio. */
    void dropAmbiguous(std::vector<Detection>& detections) const
    {
        const int n = (int)detections.size();
        if (ambiguityRatio_ <= 0 || n < 2)
            return;
        std::vector<std::vector<Point2f> > outlines(n);
        std::vector<double> areas(n, 0.);
        for (int k = 0; k < n; k++)
        {
            outlines[k] = viewOutline(detections[k].transform, db_->viewSizes()[detections[k].view]);
            areas[k] = outlines[k].empty() ? 0. : contourArea(outlines[k]);
        }
        std::vector<char> ambiguous(n, 0);
        std::vector<Point2f> common;
        for (int a = 0; a < n; a++)
            for (int b = 0; b < n && !ambiguous[a]; b++)
                if (detections[b].label != detections[a].label && areas[a] > 0 && areas[b] > 0 &&
                    detections[b].numInliers >= ambiguityRatio_ * detections[a].numInliers &&
                    intersectConvexConvex(outlines[a], outlines[b], common) >=
                        kAmbiguityOverlap * std::min(areas[a], areas[b]))
                    ambiguous[a] = 1;
        int kept = 0;
        for (int k = 0; k < n; k++)
            if (!ambiguous[k])
                detections[kept++] = detections[k];
        detections.resize(kept);
    }

    /** The view's rectangle mapped by T into the query, as a convex polygon; empty when a
    corner maps to or behind infinity. */
    static std::vector<Point2f> viewOutline(const Matx33d& T, Size viewSize)
    {
        std::vector<Point2f> corners;
        for (const Point2d& c : { Point2d(0, 0), Point2d(viewSize.width, 0), Point2d(viewSize.width, viewSize.height),
                                  Point2d(0, viewSize.height) })
        {
            const Vec3d p = T * Vec3d(c.x, c.y, 1.);
            if (!(p[2] > 1e-12) || !std::isfinite(p[0] / p[2]) || !std::isfinite(p[1] / p[2]))
                return std::vector<Point2f>();
            corners.push_back(Point2f((float)(p[0] / p[2]), (float)(p[1] / p[2])));
        }
        std::vector<Point2f> hull;
        convexHull(corners, hull);
        return hull;
    }

    /** A detected cluster of view v becomes `det`, and its matches leave the pool: its
    inliers, and a consistent second plane's (an inconsistent one's stay for later clusters).
    False when it duplicates an earlier detection: then only its inliers that the earlier
    pose explains leave the pool, or seed after seed would find them again. */
    bool takeDetection(int method, int v, const ClusterOutcome& out, const std::vector<KeyPoint>& keypoints,
                       const std::vector<Detection>& earlier, QueryState& st, Detection& det) const
    {
        const Verification& ver = out.ver;
        const std::vector<DMatch>& pool = st.live[v];
        std::vector<int> leftovers;
        if (duplicatesEarlier(ver, pool, keypoints, db_->viewKeypoints()[v], earlier, v, leftovers))
        {
            st.consume(v, leftovers);
            st.poolChanged(v);
            return false;
        }
        det.view = v;
        det.label = db_->getLabel(v);
        det.method = method;
        det.has3D = out.geometry.decision != TWO_PLANE_NO_3D_EVIDENCE;
        det.geometry = out.geometry;
        det.lenientScore = out.lenientScore;
        det.support = out.support;
        det.decision = ver.decision;
        det.transform = ver.transform;
        det.numInliers = ver.numInliers;
        det.inlierFraction = ver.inlierFraction;
        det.score = ver.score;
        if (method == RECOG3D_COMBINED)
        {
            det.classifierScores = classifierScoresOf(out);
            det.score = det.classifierScores[COMBINED_TIERED];
        }
        for (int i : ver.inliers)
            det.inliers.push_back(pool[i]);
        st.consume(v, ver.inliers);
        if (det.has3D)
        {
            const bool consistent = det.geometry.decision == TWO_PLANE_CONSISTENT;
            for (int& i : det.geometry.inliers2)
            {
                i = st.liveGlobal[v][i];
                st.consumed[i] = st.consumed[i] || consistent;
            }
            if (consistent)
            {
                if (method == RECOG3D_HOMOGRAPHY_3D)
                    det.score += (double)det.geometry.inliers2.size();
                addPose(det, keypoints, st.matches);
            }
        }
        st.poolChanged(v);
        return true;
    }

    //! Matches query descriptors against the database (the strongest keypoints only, past getMaxKeypoints()),
    //! under the caller's lockForQuery().
    void matchQuery(const std::vector<KeyPoint>& keypoints, InputArray descriptors, std::vector<DMatch>& matches) const
    {
        Mat desc = descriptors.getMat();
        CV_CheckEQ((int)keypoints.size(), desc.empty() ? 0 : desc.rows, "one descriptor row per keypoint is required");
        const int cap = db_->getMaxKeypoints();
        if (cap > 0 && (int)keypoints.size() > cap)
        {
            // Match only the strongest; the matches keep indexing the caller's keypoints.
            const std::vector<int> keep = strongestKeypoints(keypoints, cap);
            CV_LOG_WARNING(NULL, "recog3d: recognizeFeatures: " << keypoints.size() << " query keypoints, matching the "
                                 << keep.size() << " strongest (ViewDatabase::setMaxKeypoints)");
            matchLocked(*db_, selectRows(desc, keep), matches);
            for (DMatch& m : matches)
                m.queryIdx = keep[m.queryIdx];
        }
        else
            matchLocked(*db_, desc, matches);
    }

    /** Verifies cluster c against its view's live pool (`seed` indexes that pool): the method's
    verdicts composed. RECOG3D_LOWE is the lenient verdict, RECOG3D_HOMOGRAPHY H1 alone,
    RECOG3D_HOMOGRAPHY_3D the strict verdict, RECOG3D_COMBINED either of the two. */
    ClusterOutcome verifyCluster(int method, const std::vector<HoughCluster>& clusters, int c, const QueryState& st,
                                 const std::vector<KeyPoint>& keypoints, const std::vector<int>& seed,
                                 Size imageSize, double share) const
    {
        const int v = clusters[c].view;
        ClusterOutcome out;
        if (method != RECOG3D_LOWE)
        {
            out.ver = homography_->verify(keypoints, db_->viewKeypoints()[v], st.live[v], seed, Matx33d::zeros(),
                                          db_->viewSizes()[v], imageSize);
            out.h1Decision = out.ver.decision;
            out.h1Inliers = out.ver.numInliers;
        }
        const bool strict = (method == RECOG3D_HOMOGRAPHY_3D || method == RECOG3D_COMBINED) &&
                            strictVerdict(clusters, c, st, keypoints, imageSize, out);
        const bool lenient = (method == RECOG3D_LOWE || method == RECOG3D_COMBINED) &&
                             lenientVerdict(v, st, keypoints, seed, imageSize, share, method != RECOG3D_LOWE, out);
        if (method == RECOG3D_COMBINED)
            out.support = (lenient ? DETECTION_LENIENT : 0) | (strict ? DETECTION_STRICT : 0);
        out.detected = method == RECOG3D_HOMOGRAPHY ? out.h1Decision != VERIFY_REJECT : lenient || strict;
        return out;
    }

    /** The strict verdict on the fitted H1 (out.ver): accepted, or confirmed by a second,
    3D-consistent plane among the later clusters of its view (searched for an undecided H1, and
    for an accepted one when the view's intrinsics give a pose). */
    bool strictVerdict(const std::vector<HoughCluster>& clusters, int c, const QueryState& st,
                       const std::vector<KeyPoint>& keypoints, Size imageSize, ClusterOutcome& out) const
    {
        const int v = clusters[c].view;
        const int h1 = out.ver.decision;
        const bool search = h1 == VERIFY_UNDECIDED || (h1 == VERIFY_ACCEPT && hasIntrinsics(v));
        if (!twoPlane_->getSecondPlaneSearch() || !search)
            return h1 == VERIFY_ACCEPT;
        std::vector<std::vector<int> > candidates;
        const int maxCandidates = kCandidatesPerSecondCluster * twoPlane_->getMaxSecondClusters();
        for (int c2 = c + 1; c2 < (int)clusters.size() && (int)candidates.size() < maxCandidates; c2++)
            if (clusters[c2].view == v)
                candidates.push_back(st.toLive(clusters[c2].matches));
        out.geometry = twoPlane_->verify(keypoints, db_->viewKeypoints()[v], st.live[v], out.ver, candidates,
                                         homography_, db_->viewSizes()[v], imageSize);
        out.searchedSecondPlane = true;
        return h1 == VERIFY_ACCEPT || out.geometry.decision == TWO_PLANE_CONSISTENT;
    }

    /** The lenient verdict: Lowe's model on the cluster's affinity and, when H1 was fitted
    (`fittedH1`) and not rejected, on H1; the better one counts. Without a usable H1 an
    accepted affinity (or, with no H1 at all, any) becomes the reported transform. */
    bool lenientVerdict(int v, const QueryState& st, const std::vector<KeyPoint>& keypoints,
                        const std::vector<int>& seed, Size imageSize, double share, bool fittedH1,
                        ClusterOutcome& out) const
    {
        const std::vector<KeyPoint>& viewKps = db_->viewKeypoints()[v];
        const Size viewSize = db_->viewSizes()[v];
        const Verification affine = affine_->verify(keypoints, viewKps, st.live[v], seed, viewSize, imageSize, share);
        out.lenientScore = affine.score;
        bool lenient = affine.decision == VERIFY_ACCEPT;
        if (fittedH1 && out.ver.decision != VERIFY_REJECT)
        {
            const Verification onH1 = affine_->evaluate(keypoints, viewKps, out.ver.transform, out.ver.numInliers,
                                                        viewSize, imageSize, share);
            out.lenientScore = std::max(out.lenientScore, onH1.score);
            lenient = lenient || onH1.decision == VERIFY_ACCEPT;
            out.alsoExplained = affine.inliers;
        }
        else if (!fittedH1 || lenient)
        {
            out.alsoExplained.swap(out.ver.inliers);
            out.ver = affine;
        }
        else
            out.alsoExplained = affine.inliers;
        return lenient;
    }

    /** Each image's report under `classifier`: its candidate of highest score there (the first of
    equals), as applyOperatingPoint() would rank it first. */
    static void reportsOf(const std::vector<std::vector<Detection> >& candidates, int classifier,
                          std::vector<String>& reported, std::vector<double>& scores)
    {
        reported.assign(candidates.size(), String());
        scores.assign(candidates.size(), 0.);
        for (size_t i = 0; i < candidates.size(); i++)
            for (const Detection& d : candidates[i])
            {
                const double s = classifierScore(d, classifier);
                if (!cvIsNaN(s) && (reported[i].empty() || s > scores[i]))
                {
                    CV_Check(d.view, d.view >= 0 && !d.label.empty(), "a candidate must name its view and label");
                    reported[i] = d.label;
                    scores[i] = s;
                }
            }
    }

    //! The hull vertex and probabilities of calibrateCandidates(); see the header.
    static RocOperatingPoint chooseOperatingPoint(const std::vector<std::vector<Detection> >& candidates,
                                                  const std::vector<String>& labels, double costRatio,
                                                  OperatingPoint& chosen)
    {
        CV_CheckEQ(candidates.size(), labels.size(), "one label per calibration image is required");
        CV_Check(costRatio, costRatio > 0 && std::isfinite(costRatio), "costRatio must be positive and finite");
        const RecognitionRates counts = recognitionRates(std::vector<String>(labels.size()), labels);
        CV_Check(counts.positives, counts.positives > 0,
                 "calibration needs at least one positive image (a non-empty label)");
        // Every classifier's curve in one hull; `achievable` keeps its points for the corner (1, 1).
        const Ptr<RocConvexHull> hull = RocConvexHull::create();
        std::vector<RocPoint> achievable = { RocPoint("never", 0., 0., DBL_MAX) };
        std::vector<std::vector<double> > curveScores(COMBINED_NUM_CLASSIFIERS), scores(COMBINED_NUM_CLASSIFIERS);
        std::vector<std::vector<String> > reported(COMBINED_NUM_CLASSIFIERS);
        for (int c = 0; c < COMBINED_NUM_CLASSIFIERS; c++)
        {
            reportsOf(candidates, c, reported[c], scores[c]);
            for (const RecognitionRates& r : recognitionRoc(reported[c], scores[c], labels))
            {
                hull->addPoint(kClassifierNames[c], r.fpr, r.tpr, r.threshold);
                achievable.push_back(RocPoint(kClassifierNames[c], r.fpr, r.tpr, r.threshold));
                curveScores[c].push_back(r.threshold);
            }
        }
        const double m = RocConvexHull::isoPerformanceSlope(costRatio, 1., counts.negatives, counts.positives);
        RocOperatingPoint op = hull->optimalPoint(m);
        if (op.weightFirst < 1. && op.second.fpr < op.first.fpr)
            op.first = op.second;
        if (op.first.classifier == "always")
        {
            // Best achievable: the highest TPR - m FPR, the lowest FPR and then the first added among equals.
            const std::vector<RocPoint>::const_iterator best =
                std::min_element(achievable.begin(), achievable.end(), [m](const RocPoint& a, const RocPoint& b) {
                    const double va = a.tpr - m * a.fpr, vb = b.tpr - m * b.fpr;
                    return va != vb ? va > vb : a.fpr < b.fpr;
                });
            op.first = *best;
        }
        const int c = op.first.classifier == "never" ? (int)COMBINED_TIERED : classifierByName(op.first.classifier);
        chosen = OperatingPoint();
        chosen.classifier = c;
        chosen.threshold = op.first.threshold;
        if (op.first.classifier != "never")
        {
            // Halfway to the next lower report: every threshold in between gives the vertex on these
            // images, and the vertex's own score would sit on one of them. With none lower, the
            // vertex's score: no extrapolation below what calibration saw.
            const std::vector<double>& t = curveScores[c];
            const std::vector<double>::const_iterator next =
                std::upper_bound(t.begin(), t.end(), op.first.threshold, std::greater<double>());
            if (next != t.end())
                chosen.threshold = 0.5 * (op.first.threshold + *next);
        }
        op.first.threshold = chosen.threshold;
        op.second = op.first;
        op.weightFirst = 1.;
        op.fpr = op.first.fpr;
        op.tpr = op.first.tpr;
        // P(right | score) of the chosen classifier, over every image's report.
        std::vector<std::pair<double, double> > scoredOutcomes;
        for (size_t i = 0; i < labels.size(); i++)
            if (!reported[c][i].empty())
                scoredOutcomes.push_back(
                    std::make_pair(scores[c][i], reportKind(reported[c][i], labels[i]) == REPORT_RIGHT));
        fitIsotonic(scoredOutcomes, chosen.probabilityScores, chosen.probabilities);
        return op;
    }

    static int classifierByName(const String& name)
    {
        for (int c = 0; c < COMBINED_NUM_CLASSIFIERS; c++)
            if (name == kClassifierNames[c])
                return c;
        CV_Error(Error::StsParseError, "unknown RECOG3D_COMBINED classifier '" + name + "'");
    }

    static void checkClassifier(int classifier)
    {
        CV_Check(classifier, classifier >= 0 && classifier < COMBINED_NUM_CLASSIFIERS,
                 "the operating classifier must be a CombinedClassifier");
    }

    /** The operating point of a model: formats 1-4 have a threshold on COMBINED_TIERED only (format 1
    none); the probabilities must be a non-decreasing function in [0, 1] of increasing scores. */
    static OperatingPoint readOperatingPoint(const FileNode& fn)
    {
        OperatingPoint op;
        readOptional(fn, "operatingThreshold", op.threshold);
        if (cvIsNaN(op.threshold))
            CV_Error(Error::StsParseError, "HoughRecognizer::read: the operating threshold is NaN");
        String name = kClassifierNames[COMBINED_TIERED];
        readOptional(fn, "operatingClassifier", name);
        op.classifier = classifierByName(name);
        readOptional(fn, "probabilityScores", op.probabilityScores);
        readOptional(fn, "probabilities", op.probabilities);
        const std::vector<double>& x = op.probabilityScores;
        const std::vector<double>& p = op.probabilities;
        bool valid = x.size() == p.size();
        for (size_t k = 0; valid && k < x.size(); k++)
            valid = std::isfinite(x[k]) && p[k] >= 0. && p[k] <= 1. &&
                    (k == 0 || (x[k] > x[k - 1] && p[k] >= p[k - 1]));
        if (!valid)
            CV_Error(Error::StsParseError, "HoughRecognizer::read: 'probabilityScores' and 'probabilities' must be as "
                                           "long as each other, the scores finite and increasing, the probabilities "
                                           "non-decreasing in [0, 1]");
        return op;
    }

    void checkTrained() const
    {
        if (!db_->isTrained())
            CV_Error(Error::StsError, "HoughRecognizer: call train() after adding views");
    }

    static void checkIntrinsics(const Matx33d& K)
    {
        if (!isFinite(K) || !(std::abs(determinant(K)) > 1e-12))
            CV_Error(Error::StsBadArg, "intrinsics must be finite and invertible");
    }

    //! The `viewIntrinsics` of a model of `numViews` views (none in formats 1 and 2).
    static std::map<int, Matx33d> readViewIntrinsics(const FileNode& fn, int numViews)
    {
        std::map<int, Matx33d> viewK;
        const FileNode seq = fn["viewIntrinsics"];
        if (seq.empty() || seq.isNone())
            return viewK;
        if (!seq.isSeq())
            CV_Error(Error::StsParseError, "HoughRecognizer::read: 'viewIntrinsics' must be a sequence");
        for (FileNodeIterator it = seq.begin(); it != seq.end(); ++it)
        {
            int view = -1;
            Matx33d K;
            readRequired(*it, "view", view);
            readRequired(*it, "K", K);
            if (view < 0 || view >= numViews || viewK.count(view))
                CV_Error_(Error::StsParseError, ("HoughRecognizer::read: intrinsics for view %d of %d, or twice",
                                                 view, numViews));
            checkIntrinsics(K);
            viewK[view] = K;
        }
        return viewK;
    }

    static void writeChild(FileStorage& fs, const char* key, const Ptr<Algorithm>& a)
    {
        fs << key << "{";
        a->write(fs);
        fs << "}";
    }

    static void readChild(const FileNode& fn, const char* key, const Ptr<Algorithm>& a)
    {
        const FileNode n = fn[key];
        if (!n.empty())
            a->read(n);
    }

    /** A second "instance" whose inliers mostly agree with the pose of an earlier detection
    of the same view is that detection again (its leftover matches), not a new object;
    `agreeing` receives those inliers. */
    static bool duplicatesEarlier(const Verification& ver, const std::vector<DMatch>& pool,
                                  const std::vector<KeyPoint>& queryKps, const std::vector<KeyPoint>& viewKps,
                                  const std::vector<Detection>& detections, int view, std::vector<int>& agreeing)
    {
        for (const Detection& d : detections)
        {
            if (d.view != view)
                continue;
            agreeing.clear();
            for (int i : ver.inliers)
            {
                Point2d q;
                const Point2d p2(queryKps[pool[i].queryIdx].pt);
                if (project(d.transform, Point2d(viewKps[pool[i].trainIdx].pt), q) &&
                    (q - p2).dot(q - p2) <= kDuplicateDistance * kDuplicateDistance)
                    agreeing.push_back(i);
            }
            if (2 * agreeing.size() >= ver.inliers.size())
                return true;
        }
        return false;
    }

    bool hasIntrinsics(int view) const { return hasK_ || viewK_.count(view) > 0; }

    void addPose(Detection& det, const std::vector<KeyPoint>& keypoints, const std::vector<DMatch>& matches) const
    {
        if (!hasIntrinsics(det.view))
            return;
        std::map<int, Matx33d>::const_iterator it = viewK_.find(det.view);
        const Matx33d K1 = it != viewK_.end() ? it->second : K_;
        const Matx33d K2 = hasK_ ? K_ : K1;
        const std::vector<KeyPoint>& viewKps = db_->viewKeypoints()[det.view];
        std::vector<Point2d> p1, p2;
        for (const DMatch& m : det.inliers)
        {
            p1.push_back(Point2d(viewKps[m.trainIdx].pt));
            p2.push_back(Point2d(keypoints[m.queryIdx].pt));
        }
        for (int i : det.geometry.inliers2)
        {
            p1.push_back(Point2d(viewKps[matches[i].trainIdx].pt));
            p2.push_back(Point2d(keypoints[matches[i].queryIdx].pt));
        }
        twoPlane_->computePose(det.geometry, K1, K2, p1, p2);
    }

    Ptr<ViewDatabase> db_;
    Ptr<SimilarityHough> hough_;
    Ptr<AffineHoughVerifier> affine_;
    Ptr<HomographyHoughVerifier> homography_;
    Ptr<TwoPlaneEpipolarConsistency> twoPlane_;
    int method_;
    int maxClusters_;
    OperatingPoint operating_;
    double ambiguityRatio_ = 0.;
    Matx33d K_;
    bool hasK_;
    std::map<int, Matx33d> viewK_;
};

} // namespace

namespace {

//! The folder of `path`, ending in a separator ("" for a bare file name).
String folderOf(const String& path)
{
    const size_t slash = path.find_last_of("/\\");
    return slash == String::npos ? String() : path.substr(0, slash + 1);
}

Ptr<HoughRecognizer> readModel(const String& source, int flags, const Ptr<Feature2D>& features,
                               const Ptr<DescriptorMatcher>& matcher, const String& nodeName, const String& what,
                               const String& modelDir, bool mapIndex)
{
    Ptr<HoughRecognizerImpl> rec = makePtr<HoughRecognizerImpl>(features, matcher);
    try
    {
        FileStorage fs(source, flags);
        if (!fs.isOpened())
            CV_Error(Error::StsError, what + ": cannot open the model");
        const FileNode fn = nodeName.empty() ? fs.getFirstTopLevelNode() : fs[nodeName];
        if (fn.empty())
            CV_Error(Error::StsParseError, what + ": no model node" + (nodeName.empty() ? String() : " '" + nodeName + "'"));
        rec->readModel(fn, modelDir, mapIndex);
    }
    catch (const cv::Exception&)
    {
        throw;
    }
    catch (const std::exception& e)
    {
        CV_Error(Error::StsParseError, what + ": not a valid model file (" + e.what() + ")");
    }
    return rec;
}

} // namespace

namespace {

//! recognitionRoc(); `totals` receives the counts over every report (the images' counts when none).
std::vector<RecognitionRates> rocWithTotals(const std::vector<String>& reported, const std::vector<double>& scores,
                                            const std::vector<String>& labels, RecognitionRates& totals)
{
    CV_CheckEQ(reported.size(), labels.size(), "one reported label per true label is required");
    CV_CheckEQ(scores.size(), labels.size(), "one score per true label is required");
    RecognitionRates counts;
    std::vector<std::pair<double, ReportKind> > reports;
    for (size_t i = 0; i < labels.size(); i++)
    {
        (labels[i].empty() ? counts.negatives : counts.positives)++;
        const ReportKind kind = reportKind(reported[i], labels[i]);
        if (kind == REPORT_NONE)
            continue;
        CV_Check(scores[i], !cvIsNaN(scores[i]), "a reported score is NaN");
        reports.push_back(std::make_pair(scores[i], kind));
    }
    std::stable_sort(reports.begin(), reports.end(),
                     [](const std::pair<double, ReportKind>& a, const std::pair<double, ReportKind>& b) {
                         return a.first > b.first;
                     });
    std::vector<RecognitionRates> curve;
    for (size_t k = 0; k < reports.size(); k++)
    {
        counts.truePositives += reports[k].second == REPORT_RIGHT;
        counts.falsePositives += reports[k].second == REPORT_ON_NEGATIVE;
        counts.wrongLabels += reports[k].second == REPORT_WRONG_LABEL;
        if (k + 1 < reports.size() && reports[k + 1].first == reports[k].first)
            continue;
        counts.threshold = reports[k].first;
        setRates(counts);
        curve.push_back(counts);
    }
    totals = counts;
    totals.threshold = -DBL_MAX;
    setRates(totals);
    return curve;
}

} // namespace

std::vector<RecognitionRates> recognitionRoc(const std::vector<String>& reported, const std::vector<double>& scores,
                                             const std::vector<String>& labels)
{
    RecognitionRates totals;
    return rocWithTotals(reported, scores, labels, totals);
}

RecognitionRates recognitionRates(const std::vector<String>& reported, const std::vector<String>& labels)
{
    RecognitionRates totals;
    rocWithTotals(reported, std::vector<double>(labels.size()), labels, totals);
    return totals;
}

Ptr<HoughRecognizer> HoughRecognizer::load(const String& filepath, const Ptr<Feature2D>& features,
                                           const Ptr<DescriptorMatcher>& matcher, const String& nodeName,
                                           bool mapIndex)
{
    return readModel(filepath, FileStorage::READ, features, matcher, nodeName, "HoughRecognizer::load(" + filepath + ")",
                     folderOf(filepath), mapIndex);
}

void HoughRecognizer::save(const String& filename) const
{
    const String dir = folderOf(filename);
    const String name = filename.substr(dir.size());
    if (name.empty())
        CV_Error_(Error::StsBadArg, ("HoughRecognizer::save(%s): no file name", filename.c_str()));
    // Beside the target (a rename within one file system is atomic), ending as it does (the format).
    // The views' features and the kd-tree's trees or a FAISS index go to a data file named for this
    // save, so the previous model keeps its own.
    const String token = format("%llx", (unsigned long long)getTickCount());
    const String partial = dir + "partial-" + token + "-" + name;
    const String dataName = name + "." + token + ".data";
    const HoughRecognizerImpl* impl = dynamic_cast<const HoughRecognizerImpl*>(this);
    try
    {
        FileStorage fs(partial, FileStorage::WRITE);
        if (!fs.isOpened())
            CV_Error_(Error::StsError, ("HoughRecognizer::save(%s): cannot write %s", filename.c_str(),
                                        partial.c_str()));
        fs << getDefaultName() << "{";
        if (impl)
            impl->writeModel(fs, dir + dataName, dataName);
        else
            write(fs);
        fs << "}";
        fs.release();
        // FileStorage reports no short write (a full disk): the file must parse back to the model's node.
        bool readsBack = false;
        try
        {
            FileStorage check(partial, FileStorage::READ);
            readsBack = check.isOpened() && check[getDefaultName()].isMap();
        }
        catch (const std::exception&)
        {
        }
        if (!readsBack)
            CV_Error_(Error::StsError, ("HoughRecognizer::save(%s): the written file does not read back",
                                        filename.c_str()));
    }
    catch (...)
    {
        std::remove(partial.c_str());
        std::remove((dir + dataName).c_str());
        throw;
    }
    if (std::rename(partial.c_str(), filename.c_str()) != 0)
    {
        const int error = errno;
        std::remove(partial.c_str());
        std::remove((dir + dataName).c_str());
        CV_Error_(Error::StsError, ("HoughRecognizer::save(%s): cannot replace it: %s", filename.c_str(),
                                    std::strerror(error)));
    }
    // The data files of the models this one replaced, <name>.<hex digits>.data, and the index
    // files of models of format 5, <name>.<hex digits>.faiss.
    for (const String ext : { ".data", ".faiss" })
    {
        std::vector<String> files;
        glob((dir.empty() ? String("./") : dir) + name + ".*" + ext, files, false);
        for (const String& f : files)
        {
            const String base = f.substr(folderOf(f).size());
            const String middle = base.substr(name.size() + 1, base.size() - name.size() - 1 - ext.size());
            if (base != dataName && !middle.empty() && middle.find_first_not_of("0123456789abcdef") == String::npos)
                std::remove(f.c_str());
        }
    }
}

Ptr<HoughRecognizer> HoughRecognizer::loadFromString(const String& model, const Ptr<Feature2D>& features,
                                                     const Ptr<DescriptorMatcher>& matcher, const String& nodeName)
{
    return readModel(model, FileStorage::READ | FileStorage::MEMORY, features, matcher, nodeName,
                     "HoughRecognizer::loadFromString", String(), false);
}

Ptr<HoughRecognizer> HoughRecognizer::create(const Ptr<Feature2D>& features, const Ptr<DescriptorMatcher>& matcher)
{
    return makePtr<HoughRecognizerImpl>(features, matcher);
}

} // namespace cv
