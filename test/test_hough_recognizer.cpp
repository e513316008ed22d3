// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer: the methods end to end: real and rendered scenes, bad input, 3D verification and pose.
#include "test_precomp.hpp"
#include "test_recognizer_scenes.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

//! Trains on one view and recognizes one query with `method`; returns the query keypoints too.
Ptr<HoughRecognizer> recognizeOne(int method, const Mat& view, const Mat& query, std::vector<KeyPoint>& kps,
                                  std::vector<Detection>& dets)
{
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->setMethod(method);
    rec->addView(view, "view");
    rec->train();
    Mat desc;
    rec->getDatabase()->detectAndCompute(query, kps, desc);
    rec->recognizeFeatures(kps, desc, query.size(), dets);
    return rec;
}

struct GrafResult
{
    int correct = 0, inliers = 0;
    double medianError = -1;
};

//! graf1 -> graf3 with ground truth H1to3p: correct inliers (< 3 px under the truth) and
//! the median transfer error of the detection's transform over graf1 pixels that land in graf3.
GrafResult runGraf(int method)
{
    GrafResult out;
    const std::string p1 = docImage("graf1.png"), p3 = docImage("graf3.png"), ph = docImage("H1to3p.xml");
    const Mat g1 = imread(p1, IMREAD_GRAYSCALE), g3 = imread(p3, IMREAD_GRAYSCALE);
    FileStorage fs(ph, FileStorage::READ);
    Mat Hm;
    fs.getFirstTopLevelNode() >> Hm;
    const Matx33d Hgt(Hm);
    std::vector<KeyPoint> kps;
    std::vector<Detection> dets;
    Ptr<HoughRecognizer> rec = recognizeOne(method, g1, g3, kps, dets);
    if (dets.empty())
        return out;
    const Detection& d = dets[0];
    const std::vector<KeyPoint>& view = rec->getDatabase()->viewKeypoints()[0];
    out.inliers = d.numInliers;
    for (const DMatch& m : d.inliers)
        out.correct += cv::norm(mapPoint(Hgt, Point2d(view[m.trainIdx].pt)) - Point2d(kps[m.queryIdx].pt)) < 3.;
    std::vector<double> err;
    for (int y = 0; y < g1.rows; y += 10)
        for (int x = 0; x < g1.cols; x += 10)
        {
            const Point2d q = mapPoint(Hgt, Point2d(x, y));
            if (q.x < 0 || q.y < 0 || q.x > g3.cols - 1 || q.y > g3.rows - 1)
                continue;
            err.push_back(cv::norm(mapPoint(d.transform, Point2d(x, y)) - q));
        }
    std::sort(err.begin(), err.end());
    out.medianError = err[err.size() / 2];
    return out;
}

//! `object` warped by H into a textured background of `size`.
Mat warpedInto(const Mat& object, const Matx33d& H, Size size, uint64 backgroundSeed)
{
    Mat image = texturedImage(size, backgroundSeed);
    pasteWarped(image, object, H);
    return image;
}

// The real photograph: no ground truth, so the label, the count and the outline's place.
// box_warped_into_clutter_matches_the_truth checks the transform against a known one.
TEST(Recog3D_HoughRecognizer, box_in_scene)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE), scene = imread(scenePath, IMREAD_GRAYSCALE);
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_HOMOGRAPHY_3D, RECOG3D_COMBINED })
    {
        std::vector<KeyPoint> kps;
        std::vector<Detection> dets;
        recognizeOne(method, box, scene, kps, dets);
        ASSERT_EQ(1u, dets.size()) << "one box, one detection; method " << method;
        const Detection& d = dets[0];
        EXPECT_EQ("view", d.label);
        EXPECT_GE(d.numInliers, 10) << "method " << method;
        for (const Point2d& c : viewCorners(box.size()))
        {
            const Point2d q = mapPoint(d.transform, c);
            EXPECT_TRUE(Rect2d(-20, -20, scene.cols + 40, scene.rows + 40).contains(q)) << "method " << method << " " << q;
        }
    }
}

// Lowe's probability model counts a false match as n times as likely when the database keeps
// n matches per query keypoint: the same matches give the same detection at a lower score.
TEST(Recog3D_HoughRecognizer, labels_per_keypoint_lowers_the_lenient_score)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    RECOG3D_REQUIRE_IMAGE(grafPath, "graf1.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->addView(imread(grafPath, IMREAD_GRAYSCALE), "graf");
    rec->train();
    rec->setMethod(RECOG3D_LOWE);
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    std::vector<KeyPoint> kps;
    Mat desc;
    rec->getDatabase()->detectAndCompute(scene, kps, desc);
    std::vector<DMatch> matches;
    rec->getDatabase()->match(desc, matches);
    std::vector<Detection> one, four;
    rec->recognizeMatches(kps, matches, scene.size(), one);
    rec->getDatabase()->setLabelsPerKeypoint(4);
    rec->recognizeMatches(kps, matches, scene.size(), four);
    ASSERT_EQ(1u, one.size());
    ASSERT_EQ(1u, four.size());
    EXPECT_EQ("box", four[0].label);
    EXPECT_EQ(one[0].numInliers, four[0].numInliers);
    EXPECT_LT(four[0].score, one[0].score - 1.) << "log10 odds";
}

// box.png warped by a known transform into clutter: every method finds it once, and its
// transform puts the box's corners within 2 px of the truth (Lowe's affinity on an affine
// warp, which it can follow; the homography methods on a perspective one).
TEST(Recog3D_HoughRecognizer, box_warped_into_clutter_matches_the_truth)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE);
    const Matx33d affine(0.8, -0.3, 180, 0.3, 0.8, 60, 0, 0, 1);
    const Matx33d perspective(0.9, 0.15, 120, -0.1, 0.85, 90, 4e-4, 2e-4, 1);
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_HOMOGRAPHY_3D, RECOG3D_COMBINED })
    {
        const Matx33d& truth = method == RECOG3D_LOWE ? affine : perspective;
        const Mat scene = warpedInto(box, truth, Size(640, 480), 50 + method);
        std::vector<KeyPoint> kps;
        std::vector<Detection> dets;
        recognizeOne(method, box, scene, kps, dets);
        ASSERT_EQ(1u, dets.size()) << "method " << method;
        const double outline = maxCornerDistance(dets[0].transform, truth, box.size());
        std::cout << "warped box, method " << method << ": " << dets[0].numInliers << " inliers, corners "
                  << outline << " px from the truth" << std::endl;
        EXPECT_LT(outline, 2.) << "method " << method;
    }
}

// Two different objects in one query, and a third view that is not in it: exactly two
// detections, with the right labels, each within 1 px of its true transform (affine warps
// for Lowe's affinity, perspective ones for the homography methods), for every method.
TEST(Recog3D_HoughRecognizer, two_objects_and_a_distractor_view)
{
    // Blurred noise: no shape repeats inside an object, so no 3-match affinity of a repeated
    // glyph (texturedImage's letters) can pass Lowe's test by chance.
    const Mat objects[2] = { noiseImage(Size(240, 180), 61), noiseImage(Size(200, 200), 62) };
    const Matx33d perspective[2] = { Matx33d(0.9, 0.1, 40, -0.05, 0.95, 100, 3e-4, 1e-4, 1),
                                     Matx33d(1.0, -0.1, 450, 0.1, 0.9, 250, -2e-4, 3e-4, 1) };
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_HOMOGRAPHY_3D, RECOG3D_COMBINED })
    {
        Matx33d truth[2];
        Mat query = texturedImage(Size(800, 600), 64);
        for (int k = 0; k < 2; k++)
        {
            truth[k] = perspective[k];
            if (method == RECOG3D_LOWE)
                truth[k](2, 0) = truth[k](2, 1) = 0;
            pasteWarped(query, objects[k], truth[k]);
        }
        Ptr<HoughRecognizer> rec = HoughRecognizer::create();
        rec->setMethod(method);
        rec->addView(objects[0], "first");
        rec->addView(noiseImage(Size(240, 180), 63), "distractor");
        rec->addView(objects[1], "second");
        rec->train();
        std::vector<Detection> dets;
        rec->recognize(query, dets);
        ASSERT_EQ(2u, dets.size()) << "method " << method;
        std::sort(dets.begin(), dets.end(), [](const Detection& a, const Detection& b) { return a.view < b.view; });
        EXPECT_EQ("first", dets[0].label) << "method " << method;
        EXPECT_EQ("second", dets[1].label) << "method " << method;
        for (int k = 0; k < 2; k++)
        {
            const double outline = maxCornerDistance(dets[k].transform, truth[k], objects[k].size());
            std::cout << "two objects, method " << method << ", " << dets[k].label << ": " << dets[k].numInliers
                      << " inliers, corners " << outline << " px from the truth" << std::endl;
            EXPECT_LT(outline, 1.) << "method " << method << " object " << k;
        }
    }
}

TEST(Recog3D_HoughRecognizer, graf_homography_beats_affine)
{
    RECOG3D_REQUIRE_IMAGE(g1, "graf1.png");
    RECOG3D_REQUIRE_IMAGE(g3, "graf3.png");
    RECOG3D_REQUIRE_IMAGE(h, "H1to3p.xml");
    const GrafResult affine = runGraf(RECOG3D_LOWE), homography = runGraf(RECOG3D_HOMOGRAPHY);
    std::cout << "graf1->graf3 affine: " << affine.correct << "/" << affine.inliers << " correct, median error "
              << affine.medianError << " px; homography: " << homography.correct << "/" << homography.inliers
              << " correct, median error " << homography.medianError << " px" << std::endl;
    ASSERT_GE(homography.inliers, 1);
    // Measured: affine 377/532 correct, median error 10.97 px; homography 395/396, 0.34 px.
    // Lowe's half-bin tolerance (about 100 px here) sweeps in most correct matches and 155
    // wrong ones. The homography's first fit bends to the wall and the pavement below it
    // (332/453 correct, 1.67 px); the restart from the upper half of its support finds
    // the wall alone, with a lower pool loss.
    EXPECT_GT(homography.correct, affine.correct);
    EXPECT_GE(homography.correct, 360);
    EXPECT_GE((double)homography.correct / homography.inliers, 0.97);
    EXPECT_LT(homography.medianError, 0.8);
    EXPECT_LT(homography.medianError, 0.1 * affine.medianError);
}

TEST(Recog3D_HoughRecognizer, negative_image_gives_no_detection)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(otherPath, "graf1.png");
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_HOMOGRAPHY_3D })
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create();
        rec->setMethod(method);
        rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
        rec->train();
        std::vector<Detection> dets;
        rec->recognize(imread(otherPath, IMREAD_GRAYSCALE), dets);
        EXPECT_TRUE(dets.empty()) << "method " << method << ": " << dets.size() << " false detections";
    }
}

TEST(Recog3D_HoughRecognizer, synthetic_similarity_in_clutter)
{
    const Mat object = texturedImage(Size(240, 180), 1);
    Mat scene = texturedImage(Size(640, 480), 2);
    const double s = 1.3, a = 25.;
    Mat M = getRotationMatrix2D(Point2f(0, 0), a, s);  // +a: counter-clockwise on screen
    M.at<double>(0, 2) = 250;
    M.at<double>(1, 2) = 120;
    Mat warped, mask;
    warpAffine(object, warped, M, scene.size(), INTER_LINEAR);
    warpAffine(Mat(object.size(), CV_8U, Scalar(255)), mask, M, scene.size(), INTER_NEAREST);
    erode(mask, mask, Mat());
    warped.copyTo(scene, mask);
    const Matx33d truth(M.at<double>(0, 0), M.at<double>(0, 1), M.at<double>(0, 2), M.at<double>(1, 0),
                        M.at<double>(1, 1), M.at<double>(1, 2), 0, 0, 1);
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY })
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create();
        rec->setMethod(method);
        rec->addView(object, "object");
        rec->addView(texturedImage(Size(240, 180), 3), "other");
        rec->train();
        std::vector<Detection> dets;
        rec->recognize(scene, dets);
        ASSERT_FALSE(dets.empty()) << "method " << method;
        EXPECT_EQ("object", dets[0].label);
        EXPECT_LT(meanTransferError(dets[0].transform, truth, object.size()), 1.5) << "method " << method;
        for (const Detection& d : dets)
            EXPECT_EQ(0, d.view) << "the untouched view must not be detected";
    }
}

TEST(Recog3D_HoughRecognizer, bad_input)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    std::vector<Detection> dets;
    EXPECT_THROW(rec->recognize(Mat(100, 100, CV_8U, Scalar(0)), dets), cv::Exception);  // untrained
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    EXPECT_THROW(rec->recognize(Mat(), dets), cv::Exception);
    rec->recognize(Mat(1, 1, CV_8U, Scalar(7)), dets);
    EXPECT_TRUE(dets.empty());
    rec->recognize(Mat(200, 200, CV_8U, Scalar(90)), dets);  // no keypoints
    EXPECT_TRUE(dets.empty());
    EXPECT_THROW(rec->recognizeFeatures({ KeyPoint(1.f, 1.f, 3.f) }, Mat::zeros(1, 32, CV_8U), Size(10, 10), dets),
                 cv::Exception);  // binary descriptors against a SIFT database
    EXPECT_THROW(rec->recognizeMatches({ KeyPoint(1.f, 1.f, 3.f) }, { DMatch(0, 0, 4, 0.f) }, Size(10, 10), dets),
                 cv::Exception);  // no view 4
    EXPECT_THROW(rec->setMethod(7), cv::Exception);
    EXPECT_THROW(rec->recognizeFeatures({ KeyPoint(1.f, 1.f, 3.f), KeyPoint(2.f, 2.f, 3.f) },
                                        Mat::zeros(1, 128, CV_32F), Size(10, 10), dets),
                 cv::Exception);  // two keypoints, one descriptor
    EXPECT_THROW(rec->setIntrinsics(Matx33d::zeros()), cv::Exception);
    EXPECT_THROW(rec->setIntrinsics(Matx33d(1, 0, 0, 0, std::nan(""), 0, 0, 0, 1)), cv::Exception);

    // Corrupt, truncated and wrong-version model files, the views' features inside the model.
    const std::string path = cv::tempfile(".yml");
    const std::string text = modelString(rec);
    auto loadText = [&](const std::string& t) {
        {
            std::ofstream out(path);
            out << t;
        }
        return Algorithm::load<HoughRecognizer>(path);
    };
    EXPECT_THROW(loadText(text.substr(0, text.size() / 2)), cv::Exception);
    std::string future = text;
    const size_t v = future.find("format_version: 1");
    ASSERT_NE(std::string::npos, v);
    future.replace(v, 17, "format_version: 9");
    EXPECT_THROW(loadText(future), cv::Exception);
    std::string lying = text;
    const size_t c = lying.find("count: ");
    ASSERT_NE(std::string::npos, c);
    lying.replace(c, 7, "count: 9");
    EXPECT_THROW(loadText(lying), cv::Exception);
    EXPECT_THROW(loadText("%YAML:1.0\n---\nname: \"Recog3D.HoughRecognizer\"\nformat_version: \"x\"\n"),
                 cv::Exception);
    // HoughRecognizer::load() turns every failure into a cv::Exception, also where
    // OpenCV 4.6's own parser throws std::length_error (this 16-byte file, found by
    // fuzz/fuzz_model_load.cpp).
    const std::string fuzzFinding("%YAML:1.\n m:e\n :", 16);
    EXPECT_THROW(HoughRecognizer::loadFromString(fuzzFinding), cv::Exception);
    EXPECT_THROW(HoughRecognizer::loadFromString(""), cv::Exception);
    EXPECT_THROW(HoughRecognizer::load(path + ".missing"), cv::Exception);
    for (size_t cut : { text.size() / 5, text.size() / 2, text.size() - 10 })
        EXPECT_THROW(HoughRecognizer::loadFromString(text.substr(0, cut)), cv::Exception) << "cut at " << cut;
    EXPECT_THROW(HoughRecognizer::loadFromString(lying), cv::Exception);
    EXPECT_THROW(HoughRecognizer::loadFromString(text, Ptr<Feature2D>(), Ptr<DescriptorMatcher>(), "nothing"),
                 cv::Exception);
    // A descriptor header claiming 2e9 rows must fail before OpenCV allocates them
    // (found by fuzz/fuzz_model_load.cpp: FileStorage allocates from the header).
    std::string huge = text;
    const size_t d = huge.find("descriptors: !!opencv-matrix");
    ASSERT_NE(std::string::npos, d);
    const size_t r = huge.find("rows: ", d);
    huge.replace(r, huge.find('\n', r) - r, "rows: 2000000000");
    EXPECT_THROW(HoughRecognizer::loadFromString(huge), cv::Exception);
    EXPECT_NO_THROW(HoughRecognizer::loadFromString(text));
    std::remove(path.c_str());
}

// 10^5 query keypoints: the cap matches only the strongest, the object is still found,
// and the inliers index the caller's keypoints.
TEST(Recog3D_HoughRecognizer, hundred_thousand_query_keypoints_are_capped)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->setMethod(RECOG3D_HOMOGRAPHY);
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    std::vector<KeyPoint> kps;
    Mat desc;
    rec->getDatabase()->detectAndCompute(imread(scenePath, IMREAD_GRAYSCALE), kps, desc);
    const size_t real = kps.size();
    // Weak junk keypoints (response 0) with random descriptors, interleaved.
    RNG rng(99);
    std::vector<KeyPoint> many;
    Mat manyDesc(100000, desc.cols, desc.type());
    rng.fill(manyDesc, RNG::UNIFORM, 0, 60);
    std::vector<int> realAt;
    for (int i = 0; i < 100000; i++)
    {
        if (i % 50 == 0 && realAt.size() < real)
        {
            realAt.push_back(i);
            many.push_back(kps[realAt.size() - 1]);
            desc.row((int)realAt.size() - 1).copyTo(manyDesc.row(i));
        }
        else
            many.push_back(KeyPoint(rng.uniform(0.f, 300.f), rng.uniform(0.f, 200.f), 5.f, 0.f, 0.f));
    }
    ASSERT_EQ(real, realAt.size());
    rec->getDatabase()->setMaxKeypoints((int)real);
    std::vector<Detection> dets;
    rec->recognizeFeatures(many, manyDesc, Size(512, 384), dets);
    ASSERT_FALSE(dets.empty());
    EXPECT_EQ("box", dets[0].label);
    EXPECT_GE(dets[0].numInliers, 50);
    for (const DMatch& m : dets[0].inliers)
        EXPECT_TRUE(std::binary_search(realAt.begin(), realAt.end(), m.queryIdx)) << m.queryIdx;
}

TEST(Recog3D_HoughRecognizer, rendered_box_is_3d_verified_with_pose)
{
    const BoxPair box;
    const BoxRender& query = box.query;
    std::vector<KeyPoint> kps;
    Mat desc;
    // One face alone must not be enough: make the 3D check decide.
    Ptr<HoughRecognizer> rec = box.trained(0.95, kps, desc);
    rec->setIntrinsics(box.K);
    const Matx33d Rtrue = box.relativeR();
    const Vec3d ttrue = box.relativeT();
    double closedRot = 0, closedT = 0;
    for (int refinement : { POSE_REFINE_NONE, POSE_REFINE_CERES, POSE_REFINE_OPENGV })
    {
        if (!TwoPlaneEpipolarConsistency::isPoseRefinementAvailable(refinement))
            continue;
        rec->getTwoPlane()->setPoseRefinement(refinement);
        std::vector<Detection> dets;
        rec->recognizeFeatures(kps, desc, query.image.size(), dets);
        ASSERT_FALSE(dets.empty());
        const Detection& d = dets[0];
        ASSERT_TRUE(d.has3D);
        ASSERT_EQ(TWO_PLANE_CONSISTENT, d.geometry.decision);
        ASSERT_TRUE(d.geometry.hasPose);
        Vec3d rvec;
        Rodrigues(Mat(d.geometry.R * Rtrue.t()), rvec);
        const double rotErr = cv::norm(rvec) * 180. / CV_PI;
        const double tErr = std::acos(std::min(1., d.geometry.t.dot(ttrue) / cv::norm(ttrue))) * 180. / CV_PI;
        std::cout << "rendered box, pose refinement " << refinement << ": " << d.numInliers << " + "
                  << d.geometry.inliers2.size() << " inliers, Eq.7 error " << d.geometry.consistencyError
                  << ", rotation error " << rotErr << " deg, translation direction error " << tErr << " deg"
                  << std::endl;
        EXPECT_LT(rotErr, 2.);
        EXPECT_LT(tErr, 5.);
        if (refinement == POSE_REFINE_NONE)
        {
            closedRot = rotErr;
            closedT = tErr;
        }
        else
        {
            // Measured: translation 0.96 -> 0.22 (Ceres) / 0.77 deg (OpenGV); rotation
            // 0.51 -> 0.30 / 0.67 deg (OpenGV's angular error does not favour rotation here).
            EXPECT_LT(tErr, closedT) << "refinement " << refinement;
            if (refinement == POSE_REFINE_CERES)
            {
                EXPECT_LT(rotErr, closedRot);
            }
        }
    }
}

/** setSecondPlaneSearch(false) turns the second-plane search off: the box that the 3D check
verifies (with a pose) is then found by H1 and Lowe's model alone, without 3D evidence, strict
support or pose, by RECOG3D_COMBINED and RECOG3D_HOMOGRAPHY_3D alike. So does the older idiom,
no candidate cluster and no robust seed, which leaves the search nothing to try. */
TEST(Recog3D_HoughRecognizer, second_plane_search_turned_off)
{
    const BoxPair box;
    std::vector<KeyPoint> kps;
    Mat desc;
    Ptr<HoughRecognizer> rec = box.trained(0.95, kps, desc);
    rec->setIntrinsics(box.K);
    for (int method : { RECOG3D_COMBINED, RECOG3D_HOMOGRAPHY_3D })
    {
        rec->setMethod(method);
        for (bool switchOff : { true, false })
        {
            const Ptr<TwoPlaneEpipolarConsistency> tp = rec->getTwoPlane();
            tp->setSecondPlaneSearch(true);
            tp->setMaxSecondClusters(10);
            tp->setRobustSecondSeed(true);
            std::vector<Detection> dets;
            rec->recognizeFeatures(kps, desc, box.query.image.size(), dets);
            ASSERT_FALSE(dets.empty()) << "method " << method;
            EXPECT_EQ(TWO_PLANE_CONSISTENT, dets[0].geometry.decision) << "method " << method;
            EXPECT_TRUE(dets[0].geometry.hasPose) << "method " << method;

            if (switchOff)
                tp->setSecondPlaneSearch(false);
            else
            {
                tp->setMaxSecondClusters(0);
                tp->setRobustSecondSeed(false);
            }
            rec->recognizeFeatures(kps, desc, box.query.image.size(), dets);
            if (method == RECOG3D_HOMOGRAPHY_3D)
            {
                // Strict only: H1 alone is not accepted (acceptFraction 0.95).
                EXPECT_TRUE(dets.empty());
                continue;
            }
            ASSERT_FALSE(dets.empty());
            EXPECT_EQ("box", dets[0].label);
            EXPECT_EQ(DETECTION_LENIENT, dets[0].support);
            EXPECT_FALSE(dets[0].has3D);
            EXPECT_EQ(TWO_PLANE_NO_3D_EVIDENCE, dets[0].geometry.decision);
            EXPECT_FALSE(dets[0].geometry.hasPose);
        }
    }
    EXPECT_THROW(rec->getTwoPlane()->setMaxSecondClusters(-1), cv::Exception);
    rec->getTwoPlane()->setSecondPlaneSearch(false);
    const Ptr<TwoPlaneEpipolarConsistency> back =
        throughFileStorage(rec->getTwoPlane(), TwoPlaneEpipolarConsistency::create());
    EXPECT_FALSE(back->getSecondPlaneSearch());
    EXPECT_TRUE(TwoPlaneEpipolarConsistency::create()->getSecondPlaneSearch());
}

// One home for the Hough bins: Lowe's tolerances follow the recognizer's SimilarityHough, and a
// model's stale copy of them in the affine node (older models wrote one; here a negative one)
// is not read.
TEST(Recog3D_HoughRecognizer, affine_tolerances_are_the_hough_bins)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE);
    rec->addView(box, "box");
    rec->train();
    EXPECT_EQ(rec->getHough(), rec->getAffineVerifier()->getHough());
    const std::vector<KeyPoint>& kps = rec->getDatabase()->viewKeypoints()[0];
    auto score = [&](const Ptr<HoughRecognizer>& r) {
        return r->getAffineVerifier()->evaluate(kps, kps, Matx33d::eye(), 20, box.size(), box.size()).score;
    };
    const double atDefault = score(rec);
    rec->getHough()->setOrientationBin(45);
    EXPECT_LT(score(rec), atDefault);
    rec->getHough()->setOrientationBin(30);

    std::string model = modelString(rec);
    const size_t affine = model.find("affine:");
    const size_t line = model.find("maxIterations:", affine);
    ASSERT_NE(std::string::npos, line);
    const size_t start = model.rfind('\n', line) + 1;
    model.insert(start, model.substr(start, line - start) + "orientationBin: -30.\n");
    const Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(model);
    EXPECT_EQ(back->getHough(), back->getAffineVerifier()->getHough());
    EXPECT_EQ(atDefault, score(back));
}

// With intrinsics, a detection accepted on its inlier fraction alone still gets the
// second-plane search for its pose; without them it does not.
TEST(Recog3D_HoughRecognizer, accepted_detection_gets_a_pose_when_intrinsics_are_set)
{
    const BoxPair box;
    const BoxRender& query = box.query;
    std::vector<KeyPoint> kps;
    Mat desc;
    Ptr<HoughRecognizer> rec = box.trained(0.05, kps, desc);
    std::vector<Detection> plain, posed;
    rec->recognizeFeatures(kps, desc, query.image.size(), plain);
    ASSERT_FALSE(plain.empty());
    EXPECT_EQ(VERIFY_ACCEPT, plain[0].decision);
    EXPECT_FALSE(plain[0].has3D);
    rec->setIntrinsics(box.K);
    rec->recognizeFeatures(kps, desc, query.image.size(), posed);
    ASSERT_FALSE(posed.empty());
    const Detection& d = posed[0];
    EXPECT_EQ(VERIFY_ACCEPT, d.decision);
    std::cout << "accepted: " << d.numInliers << " inliers, fraction " << d.inlierFraction << "; second plane "
              << d.geometry.inliers2.size() << " inliers, decision " << d.geometry.decision << " flags "
              << d.geometry.flags << ", Eq.7 " << d.geometry.consistencyError << std::endl;
    ASSERT_EQ(TWO_PLANE_CONSISTENT, d.geometry.decision);
    ASSERT_TRUE(d.geometry.hasPose);
    const Matx33d Rtrue = box.relativeR();
    Vec3d rvec;
    Rodrigues(Mat(d.geometry.R * Rtrue.t()), rvec);
    EXPECT_LT(cv::norm(rvec) * 180. / CV_PI, 2.);
}

/** A ghost of the object (its matches 6 px off the detection's pose, say a second,
blurred print) is that detection again: it is not reported, and its matches leave the
pool. A second instance 15 px away, which shares Hough bins with the ghost, is a
detection of its own. (Without the ghost's matches leaving the pool the detections are
the same here: clusters mostly of explained matches are skipped anyway. What it saves,
re-finding the ghost from seed after seed, shows in the real sets' times, doc/results.md.) */
TEST(Recog3D_HoughRecognizer, ghost_of_a_detection_is_that_detection_again)
{
    RNG rng(91), noise = noiseGenerator(91);
    const Size size(640, 480);
    const Matx33d H = Matx33d(0.8, -0.1, 90, 0.1, 0.8, 60, 0, 0, 1);
    std::vector<KeyPoint> train, query;
    std::vector<DMatch> matches;
    for (int i = 0; i < 400; i++)
        train.push_back(KeyPoint(Point2f(rng.uniform(0.f, 639.f), rng.uniform(0.f, 479.f)), rng.uniform(6.f, 24.f),
                                 rng.uniform(0.f, 360.f)));
    // group 0: the object (train 0-159); 1: its ghost at +6 px (train 0-99);
    // 2: a second instance at +15 px (train 160-229); 3: outliers.
    std::vector<int> group;
    const auto add = [&](int t, const KeyPoint& q, int g) {
        matches.push_back(DMatch((int)query.size(), t, 0, 0.f));
        query.push_back(q);
        group.push_back(g);
    };
    for (int t = 0; t < 160; t++)
        add(t, mapKeypoint(H, train[t], noise, 0.5, 0.05), 0);
    for (int t = 0; t < 100; t++)
        add(t, mapKeypoint(Matx33d(1, 0, 6, 0, 1, 0, 0, 0, 1) * H, train[t], noise, 0.5, 0.05), 1);
    for (int t = 160; t < 230; t++)
        add(t, mapKeypoint(Matx33d(1, 0, 15, 0, 1, 0, 0, 0, 1) * H, train[t], noise, 0.5, 0.05), 2);
    for (int i = 0; i < 100; i++)
        add(rng.uniform(0, 400),
            KeyPoint(Point2f(rng.uniform(0.f, 639.f), rng.uniform(0.f, 479.f)), rng.uniform(6.f, 24.f),
                     rng.uniform(0.f, 360.f)),
            3);
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addViewFeatures(train, Mat(400, 128, CV_32F, Scalar(0)), "object", size);
    rec->train();
    rec->setMethod(RECOG3D_HOMOGRAPHY);
    std::vector<Detection> dets;
    rec->recognizeMatches(query, matches, size, dets);
    ASSERT_EQ(2u, dets.size());
    for (int k = 0; k < 2; k++)
    {
        // Every inlier from one group: the object, then the second instance.
        std::vector<int> count(4, 0);
        for (const DMatch& m : dets[k].inliers)
            count[group[m.queryIdx]]++;
        const int g = k == 0 ? 0 : 2;
        EXPECT_EQ(dets[k].numInliers, count[g]) << "detection " << k;
        EXPECT_GE(count[g], k == 0 ? 150 : 60) << "detection " << k;
    }
}

// Binary descriptors end to end (the Hamming path): ORB and AKAZE find box.png warped into
// clutter with the right label and transform, nothing in an image without it, and their
// CV_8U descriptors and detections survive a save and load.
TEST(Recog3D_HoughRecognizer, binary_descriptors_end_to_end)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE);
    const Matx33d truth(0.9, 0.15, 120, -0.1, 0.85, 90, 4e-4, 2e-4, 1);
    const Mat scene = warpedInto(box, truth, Size(640, 480), 70), negative = texturedImage(Size(640, 480), 71);
    const Ptr<Feature2D> detectors[] = { ORB::create(3000), AKAZE::create() };
    for (const Ptr<Feature2D>& features : detectors)
    {
        const std::string name = features->getDefaultName();
        Ptr<HoughRecognizer> rec = HoughRecognizer::create(features);
        rec->addView(box, "box");
        rec->train();
        ASSERT_EQ(CV_8U, rec->getDatabase()->getViewDescriptors(0).type()) << name;
        std::vector<Detection> dets;
        rec->recognize(scene, dets);
        ASSERT_EQ(1u, dets.size()) << name;
        EXPECT_EQ("box", dets[0].label) << name;
        const double outline = maxCornerDistance(dets[0].transform, truth, box.size());
        std::cout << name << ": " << dets[0].numInliers << " inliers, corners " << outline << " px from the truth"
                  << std::endl;
        EXPECT_LT(outline, 2.) << name;
        std::vector<Detection> none;
        rec->recognize(negative, none);
        EXPECT_TRUE(none.empty()) << name << ": " << none.size() << " detections in clutter";

        const std::string path = cv::tempfile(".yml");
        rec->save(path);
        const Ptr<HoughRecognizer> back = HoughRecognizer::load(path, features);
        removeModel(path);
        const Mat stored = back->getDatabase()->getViewDescriptors(0);
        ASSERT_EQ(CV_8U, stored.type()) << name;
        EXPECT_EQ(0., cv::norm(stored, rec->getDatabase()->getViewDescriptors(0), NORM_INF)) << name;
        std::vector<Detection> again;
        back->recognize(scene, again);
        expectSameDetections(dets, again, name + " after save and load");
    }
}

}} // namespace
