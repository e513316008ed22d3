// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer: the combined classifier: calibration on the ROC hull, the operating point, probabilities.
#include "test_precomp.hpp"
#include "test_recognizer_scenes.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

//! One face of the box printed flat and pasted into clutter: the same texture, no second plane.
Mat renderFlatDecoy(const Mat& face, double angleDeg, uint64 backgroundSeed)
{
    Mat img = texturedImage(Size(640, 480), backgroundSeed);
    const double a = angleDeg * CV_PI / 180., c = 0.8 * std::cos(a), s = 0.8 * std::sin(a);
    const Matx33d H = Matx33d(1, 0, 320, 0, 1, 240, 0, 0, 1) * Matx33d(c, -s, 0, s, c, 0, 0, 0, 1) *
                      Matx33d(1, 0, -(face.cols - 1) * 0.5, 0, 1, -(face.rows - 1) * 0.5, 0, 0, 1);
    Mat warped, mask;
    warpPerspective(face, warped, Mat(H), img.size());
    warpPerspective(Mat(face.size(), CV_8U, Scalar(255)), mask, Mat(H), img.size(), INTER_NEAREST);
    warped.copyTo(img, mask);
    return img;
}

//! The best candidate of the combined method on an image (view = -1: none).
Detection bestCandidate(const Ptr<HoughRecognizer>& rec, const Mat& image)
{
    const double threshold = rec->getOperatingThreshold();
    rec->setOperatingThreshold(-DBL_MAX);
    std::vector<Detection> dets;
    rec->recognize(image, dets);
    rec->setOperatingThreshold(threshold);
    return dets.empty() ? Detection() : dets[0];
}

/** Calibration images on which H1's inlier count separates better than Lowe's log-odds at low FPR:
eight positives with 30-60 inliers and mediocre log-odds, and four negatives whose candidates
have high log-odds and at most 12 inliers (the confident lenient false positives of a flat
look-alike). Image 12 has two candidates: the one with more inliers ranks lower in the tiers. */
void homographyDominatedSet(std::vector<std::vector<Detection> >& candidates, std::vector<String>& labels)
{
    const double none = std::nan("");
    candidates.clear();
    labels.clear();
    for (int i = 0; i < 8; i++)
    {
        const double lowe = 1. + 0.25 * i;
        candidates.push_back({ candidate("box", lowe / (1. + lowe), lowe, 30. + 4. * i, none, none) });
        labels.push_back("box");
    }
    for (int i = 0; i < 4; i++)
    {
        const double lowe = 4. + i;
        candidates.push_back({ candidate("box", lowe / (1. + lowe), lowe, 6. + 2. * i, none, none) });
        labels.push_back("");
    }
    candidates.push_back({ candidate("toy", 0.8, 4., 8., none, none), candidate("box", 0.5, 1., 50., none, none) });
    labels.push_back("box");
}

/** The paper's 3.3 at run time: a calibrated operating point keeps only the strict verdict when
lenient false positives cost more than they gain. The box (two faces, a 3D-consistent pair of
planes) is then accepted through the strict path although its lenient score is below the
threshold, and a flat print of one face, which Lowe's model accepts, is rejected. The threshold
is calibrated on other renders (other viewpoint, other clutter) than the ones scored. */
TEST(Recog3D_HoughRecognizer, combined_accepts_the_box_through_the_strict_path_and_rejects_a_flat_decoy)
{
    const BoxPair box;
    const std::vector<Mat> faces = { texturedImage(Size(400, 400), 21), texturedImage(Size(400, 400), 22) };
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    EXPECT_EQ(RECOG3D_COMBINED, rec->getMethod());  // the default
    EXPECT_EQ(0., rec->getOperatingThreshold());
    // One face alone must not be enough for the strict verdict: make the 3D check decide.
    rec->getHomographyVerifier()->setAcceptFraction(0.95);
    rec->addView(box.view.image, "box");
    rec->train();

    // Validation: another viewpoint of the box, and flat decoys (negatives: not the box).
    const Detection valBox = bestCandidate(rec, renderBox(box.K, -35, faces, 41).image);
    const Detection valDecoy1 = bestCandidate(rec, renderFlatDecoy(faces[0], 10, 42));
    const Detection valDecoy2 = bestCandidate(rec, renderFlatDecoy(faces[1], -15, 43));
    for (const Detection* d : { &valBox, &valDecoy1, &valDecoy2 })
        std::cout << "support " << d->support << " score " << d->score << " H1 " << d->numInliers << " fraction "
                  << d->inlierFraction << " decision " << d->decision << "; two-plane " << d->geometry.decision
                  << " flags " << d->geometry.flags << " H2 " << d->geometry.inliers2.size() << " Eq.7 "
                  << d->geometry.consistencyError << " relative " << d->geometry.relativeError << " parallax "
                  << d->geometry.parallax << " (" << d->geometry.parallaxPx << " px), Sampson "
                  << d->geometry.sampsonError << std::endl;
    ASSERT_EQ(DETECTION_LENIENT | DETECTION_STRICT, valBox.support);
    ASSERT_EQ(DETECTION_LENIENT, valDecoy1.support);
    ASSERT_EQ(DETECTION_LENIENT, valDecoy2.support);
    const RocOperatingPoint op = rec->calibrateDetections({ valBox, valDecoy1, valDecoy2 }, { "box", "", "" }, 1.);
    // The hull: the strict box alone is (0, 1); a decoy costs FPR 1/3 for no TPR. The threshold
    // lies halfway between the box's score and the better decoy's.
    EXPECT_EQ(0., op.fpr);
    EXPECT_EQ(1., op.tpr);
    EXPECT_DOUBLE_EQ(0.5 * (valBox.score + std::max(valDecoy1.score, valDecoy2.score)), rec->getOperatingThreshold());
    EXPECT_GE(rec->getOperatingThreshold(), 1.);

    // Scored images: the query render and a new decoy.
    std::vector<Detection> dets;
    rec->recognize(box.query.image, dets);
    ASSERT_FALSE(dets.empty());
    const Detection& d = dets[0];
    EXPECT_EQ("box", d.label);
    EXPECT_TRUE(d.support & DETECTION_STRICT);
    EXPECT_EQ(TWO_PLANE_CONSISTENT, d.geometry.decision);
    // Its lenient tier alone would not pass.
    EXPECT_LT(d.lenientScore / (1. + d.lenientScore), rec->getOperatingThreshold());
    const Mat decoy = renderFlatDecoy(faces[0], -5, 44);
    const Detection decoyCandidate = bestCandidate(rec, decoy);
    ASSERT_EQ(DETECTION_LENIENT, decoyCandidate.support);  // Lowe's model would report it
    rec->recognize(decoy, dets);
    EXPECT_TRUE(dets.empty());
}

TEST(Recog3D_HoughRecognizer, calibration_picks_the_hull_vertex_of_the_cost_ratio)
{
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    // Scores 1.5 (right), 0.9 (right), 0.8 (a negative), 0.7 (right), 0.6 (wrong label); one image without a detection.
    std::vector<Detection> best(6);
    const double scores[] = { 1.5, 0.9, 0.8, 0.7, 0.6 };
    const char* found[] = { "a", "a", "b", "a", "b" };
    for (int i = 0; i < 5; i++)
    {
        best[i].view = 0;
        best[i].label = found[i];
        best[i].score = scores[i];
    }
    const std::vector<String> labels = { "a", "a", "", "a", "a", "a" };
    // (FPR = reports on the 1 negative / 1, TPR = right labels / 5 positives.) Points: (0, 0.4) at
    // 0.9, (1, 0.6) at 0.7 and at 0.6 (the wrong label is a miss). The corner (1, 1) cannot be
    // reached: the sixth image has no candidate. Equal costs give m = 1 / 5, and TPR - m FPR is 0.4
    // at both points: the one of lower FPR is taken, halfway to the next report's score (0.8).
    RocOperatingPoint op = rec->calibrateDetections(best, labels, 1.);
    EXPECT_DOUBLE_EQ(0.85, rec->getOperatingThreshold());
    EXPECT_EQ(COMBINED_TIERED, rec->getOperatingClassifier());
    EXPECT_EQ("tiered", op.first.classifier);
    EXPECT_EQ(0., op.fpr);
    EXPECT_DOUBLE_EQ(2. / 5., op.tpr);
    // Reports on negatives nearly free: down to 0.7, halfway to 0.6, which adds only a wrong label.
    op = rec->calibrateDetections(best, labels, 1e-3);
    EXPECT_DOUBLE_EQ(0.65, rec->getOperatingThreshold());
    EXPECT_EQ(1., op.fpr);
    EXPECT_DOUBLE_EQ(3. / 5., op.tpr);
    rec->calibrateDetections(best, labels, 0.5);
    EXPECT_DOUBLE_EQ(0.65, rec->getOperatingThreshold());
    // False reports very costly: still no report on the negative.
    rec->calibrateDetections(best, labels, 1e3);
    EXPECT_DOUBLE_EQ(0.85, rec->getOperatingThreshold());
    // Bad input is a cv::Exception, and leaves the operating point as it was.
    EXPECT_THROW(rec->calibrateDetections(best, std::vector<String>(5, "a"), 1.), cv::Exception);
    EXPECT_THROW(rec->calibrateDetections(best, std::vector<String>(6), 1.), cv::Exception);
    EXPECT_THROW(rec->calibrateDetections(best, labels, 0.), cv::Exception);
    EXPECT_THROW(rec->calibrateDetections(best, labels, std::nan("")), cv::Exception);
    std::vector<Detection> nanScore = best;
    nanScore[1].score = std::nan("");
    EXPECT_THROW(rec->calibrateDetections(nanScore, labels, 1.), cv::Exception);
    EXPECT_DOUBLE_EQ(0.85, rec->getOperatingThreshold());
    EXPECT_THROW(rec->setOperatingThreshold(std::nan("")), cv::Exception);
    EXPECT_THROW(rec->setOperatingClassifier(COMBINED_NUM_CLASSIFIERS), cv::Exception);
    EXPECT_THROW(rec->setOperatingClassifier(-1), cv::Exception);
}

TEST(Recog3D_HoughRecognizer, rates_have_one_definition)
{
    // Images: a right label, a wrong label, a positive without a report, two negatives (one reported).
    const std::vector<String> labels = { "a", "a", "b", "", "" };
    const std::vector<String> reported = { "a", "b", "", "a", "" };
    const RecognitionRates r = recognitionRates(reported, labels);
    EXPECT_EQ(3, r.positives);
    EXPECT_EQ(2, r.negatives);
    EXPECT_EQ(1, r.truePositives);
    EXPECT_EQ(1, r.falsePositives);
    EXPECT_EQ(1, r.wrongLabels);
    EXPECT_DOUBLE_EQ(1. / 3., r.tpr);
    EXPECT_DOUBLE_EQ(1. / 2., r.fpr);
    EXPECT_DOUBLE_EQ(1. / 3., r.wrongLabelRate);
    // The curve: one point per distinct score, highest first; an unreported image's score is ignored.
    EXPECT_THROW(recognitionRoc(reported, { 3., 1. }, labels), cv::Exception);
    const std::vector<RecognitionRates> curve = recognitionRoc(reported, { 3., 1., std::nan(""), 2., 9. }, labels);
    ASSERT_EQ(3u, curve.size());
    EXPECT_EQ(3., curve[0].threshold);
    EXPECT_DOUBLE_EQ(1. / 3., curve[0].tpr);
    EXPECT_EQ(0., curve[0].fpr);
    EXPECT_EQ(2., curve[1].threshold);
    EXPECT_DOUBLE_EQ(0.5, curve[1].fpr);
    EXPECT_EQ(0., curve[1].wrongLabelRate);
    EXPECT_EQ(1., curve[2].threshold);
    EXPECT_DOUBLE_EQ(1. / 3., curve[2].wrongLabelRate);
    EXPECT_EQ(r.truePositives, curve.back().truePositives);
    EXPECT_THROW(recognitionRoc(reported, { std::nan(""), 1., 0., 2., 9. }, labels), cv::Exception);
    // No negatives: FPR 0; no positives: TPR and wrong-label rate 0.
    EXPECT_EQ(0., recognitionRates({ "a" }, { "a" }).fpr);
    EXPECT_EQ(0., recognitionRates({ "a" }, { "" }).tpr);
    EXPECT_EQ(1., recognitionRates({ "a" }, { "" }).fpr);
    EXPECT_THROW(recognitionRates({ "a" }, { "a", "" }), cv::Exception);
}

TEST(Recog3D_HoughRecognizer, calibration_takes_the_classifier_that_dominates_at_low_fpr)
{
    std::vector<std::vector<Detection> > candidates;
    std::vector<String> labels;
    homographyDominatedSet(candidates, labels);
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    // False positives costly: only H1's inliers reach TPR 1 with no report on a negative.
    const RocOperatingPoint op = rec->calibrateCandidates(candidates, labels, 100.);
    EXPECT_EQ("h1_inliers", op.first.classifier);
    EXPECT_EQ(COMBINED_H1_INLIERS, rec->getOperatingClassifier());
    EXPECT_EQ(0., op.fpr);
    EXPECT_EQ(1., op.tpr);
    // Halfway between the lowest positive (30 inliers) and the highest negative (12).
    EXPECT_DOUBLE_EQ(21., rec->getOperatingThreshold());
    // Applied: every positive keeps its right candidate first, scored by its inliers; negatives go.
    std::vector<String> reported(labels.size());
    for (size_t i = 0; i < candidates.size(); i++)
    {
        std::vector<Detection> dets = candidates[i];
        rec->applyOperatingPoint(dets);
        if (labels[i].empty())
        {
            EXPECT_TRUE(dets.empty()) << "image " << i;
            continue;
        }
        ASSERT_FALSE(dets.empty()) << "image " << i;
        EXPECT_EQ("box", dets[0].label);
        EXPECT_EQ(dets[0].classifierScores[COMBINED_H1_INLIERS], dets[0].score);
        EXPECT_GE(dets[0].probability, 0.);
        EXPECT_LE(dets[0].probability, 1.);
        reported[i] = dets[0].label;
    }
    // What calibration promised is what the shared definition measures on the same images.
    const RecognitionRates measured = recognitionRates(reported, labels);
    EXPECT_EQ(op.fpr, measured.fpr);
    EXPECT_EQ(op.tpr, measured.tpr);
    // Where misses cost more, the same vertex: it has no miss to trade for.
    const RocOperatingPoint lenient = rec->calibrateCandidates(candidates, labels, 0.01);
    EXPECT_EQ("h1_inliers", lenient.first.classifier);
    EXPECT_EQ(1., lenient.tpr);
    EXPECT_EQ(0., lenient.fpr);
}

TEST(Recog3D_HoughRecognizer, recognize_applies_the_calibrated_classifier)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = boxRecognizer(boxPath);
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    std::vector<Detection> before;
    rec->recognize(scene, before);
    ASSERT_FALSE(before.empty());
    ASSERT_EQ((size_t)COMBINED_NUM_CLASSIFIERS, before[0].classifierScores.size());
    EXPECT_EQ(-1., before[0].probability);  // uncalibrated
    EXPECT_EQ(before[0].classifierScores[COMBINED_TIERED], before[0].score);
    const double inliers = before[0].classifierScores[COMBINED_H1_INLIERS];
    ASSERT_FALSE(cvIsNaN(inliers));
    EXPECT_EQ(before[0].numInliers, (int)inliers);

    std::vector<std::vector<Detection> > candidates;
    std::vector<String> labels;
    homographyDominatedSet(candidates, labels);
    rec->calibrateCandidates(candidates, labels, 100.);
    ASSERT_EQ(COMBINED_H1_INLIERS, rec->getOperatingClassifier());
    std::vector<Detection> after;
    rec->recognize(scene, after);
    ASSERT_FALSE(after.empty());
    EXPECT_EQ("box", after[0].label);
    EXPECT_EQ(inliers, after[0].score);
    // Above the mean score of the block of right reports (44.7 inliers): probability 1.
    EXPECT_GT(inliers, 45.);
    EXPECT_EQ(1., after[0].probability);
    EXPECT_EQ(before[0].transform, after[0].transform);
    // Kept through save and load.
    Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(modelString(rec));
    EXPECT_EQ(COMBINED_H1_INLIERS, back->getOperatingClassifier());
    EXPECT_EQ(rec->getOperatingThreshold(), back->getOperatingThreshold());
    std::vector<Detection> loaded;
    back->recognize(scene, loaded);
    expectSameDetections(after, loaded, "combined, calibrated on H1's inliers");
    ASSERT_FALSE(loaded.empty());
    EXPECT_EQ(after[0].probability, loaded[0].probability);
    // A model of the previous format has a threshold on the tiers only, and loads with it.
    const std::string model = modelString(rec);
    Ptr<HoughRecognizer> older = HoughRecognizer::loadFromString(olderModel(model, 4, "operatingClassifier"));
    EXPECT_EQ(COMBINED_TIERED, older->getOperatingClassifier());
    // Probabilities that fall as the score rises, or are not in [0, 1], are refused.
    const size_t at = model.find("probabilities:");
    ASSERT_NE(std::string::npos, at);
    const size_t end = model.find('\n', at);
    for (const char* bad : { "probabilities: [ 1., 0. ]", "probabilities: [ 0., 2. ]", "probabilities: [ 0. ]" })
    {
        std::string corrupt = model;
        corrupt.replace(at, end - at, bad);
        EXPECT_THROW(HoughRecognizer::loadFromString(corrupt), cv::Exception) << bad;
    }
    std::string unknown = model;
    unknown.replace(unknown.find("h1_inliers"), 10, "h9_inliers");
    EXPECT_THROW(HoughRecognizer::loadFromString(unknown), cv::Exception);
    // Another classifier drops the probabilities; the threshold stays.
    rec->setOperatingClassifier(COMBINED_LOWE);
    rec->recognize(scene, after);
    ASSERT_FALSE(after.empty());
    EXPECT_EQ(-1., after[0].probability);
    EXPECT_EQ(after[0].lenientScore, after[0].score);
}

TEST(Recog3D_HoughRecognizer, calibrated_probability_is_isotonic)
{
    // Reports scored 1..4 under the tiers, right at 2 and 4: pooling gives blocks (1: 0), (2.5: 0.5), (4: 1).
    std::vector<Detection> best(4);
    const std::vector<String> labels = { "a", "a", "a", "a" };
    const char* found[] = { "b", "a", "b", "a" };
    for (int i = 0; i < 4; i++)
    {
        best[i].view = 0;
        best[i].label = found[i];
        best[i].score = 1. + i;
    }
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->calibrateDetections(best, labels, 1.);
    std::vector<Detection> probe;
    for (double score : { 0., 1., 2., 2.5, 3., 4., 9. })
    {
        Detection d;
        d.view = 0;
        d.label = "a";
        d.score = score;
        probe.push_back(d);
    }
    rec->setOperatingThreshold(-DBL_MAX);
    rec->applyOperatingPoint(probe);
    ASSERT_EQ(7u, probe.size());
    // By score, highest first: 9, 4, 3, 2.5, 2, 1, 0; linear between the knots, flat beyond them.
    const double expected[] = { 1., 1., 0.5 + (0.5 / 1.5) * 0.5, 0.5, (1. / 1.5) * 0.5, 0., 0. };
    for (int k = 0; k < 7; k++)
        EXPECT_NEAR(expected[k], probe[k].probability, 1e-12) << "score " << probe[k].score;
}

}} // namespace
