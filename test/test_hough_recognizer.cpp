// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

namespace opencv_test { namespace {

using namespace recog3d_test;

std::vector<Point2d> viewCorners(Size s)
{
    return { Point2d(0, 0), Point2d(s.width - 1, 0), Point2d(s.width - 1, s.height - 1), Point2d(0, s.height - 1) };
}

double maxCornerDistance(const Matx33d& A, const Matx33d& B, Size s)
{
    double d = 0;
    for (const Point2d& c : viewCorners(s))
        d = std::max(d, cv::norm(mapPoint(A, c) - mapPoint(B, c)));
    return d;
}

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

//! Seeded uniform noise blurred at 2 px: many distinct SIFT features, none repeated.
Mat noiseImage(Size size, uint64 seed)
{
    RNG rng(seed);
    Mat img(size, CV_8UC1);
    rng.fill(img, RNG::UNIFORM, 0, 256);
    GaussianBlur(img, img, Size(0, 0), 2);
    normalize(img, img, 0, 255, NORM_MINMAX);
    return img;
}

//! Pastes `object` warped by H into `image`.
void pasteWarped(Mat& image, const Mat& object, const Matx33d& H)
{
    Mat warped, mask;
    warpPerspective(object, warped, Mat(H), image.size(), INTER_LINEAR);
    warpPerspective(Mat(object.size(), CV_8U, Scalar(255)), mask, Mat(H), image.size(), INTER_NEAREST);
    erode(mask, mask, Mat());
    warped.copyTo(image, mask);
}

//! `object` warped by H into a textured background of `size`.
Mat warpedInto(const Mat& object, const Matx33d& H, Size size, uint64 backgroundSeed)
{
    Mat image = texturedImage(size, backgroundSeed);
    pasteWarped(image, object, H);
    return image;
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

template <typename M> bool sameBits(const M& x, const M& y) { return std::memcmp(x.val, y.val, sizeof(x.val)) == 0; }

//! Same detections, bit for bit (transforms, the second plane, F and the pose compared exactly).
void expectSameDetections(const std::vector<Detection>& a, const std::vector<Detection>& b, const std::string& where)
{
    ASSERT_EQ(a.size(), b.size()) << where;
    for (size_t k = 0; k < a.size(); k++)
    {
        EXPECT_EQ(a[k].view, b[k].view) << where;
        EXPECT_EQ(a[k].label, b[k].label) << where;
        EXPECT_EQ(a[k].score, b[k].score) << where;
        EXPECT_EQ(a[k].numInliers, b[k].numInliers) << where;
        EXPECT_EQ(a[k].support, b[k].support) << where;
        EXPECT_EQ(a[k].lenientScore, b[k].lenientScore) << where;
        EXPECT_EQ(a[k].has3D, b[k].has3D) << where;
        EXPECT_EQ(a[k].geometry.decision, b[k].geometry.decision) << where;
        EXPECT_EQ(a[k].geometry.inliers2, b[k].geometry.inliers2) << where;
        EXPECT_EQ(a[k].geometry.consistencyError, b[k].geometry.consistencyError) << where;
        EXPECT_EQ(a[k].geometry.hasPose, b[k].geometry.hasPose) << where;
        EXPECT_TRUE(sameBits(a[k].transform, b[k].transform)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.H2, b[k].geometry.H2)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.F, b[k].geometry.F)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.R, b[k].geometry.R)) << where;
        EXPECT_TRUE(sameBits(a[k].geometry.t, b[k].geometry.t)) << where;
        ASSERT_EQ(a[k].inliers.size(), b[k].inliers.size()) << where;
        for (size_t i = 0; i < a[k].inliers.size(); i++)
            EXPECT_TRUE(a[k].inliers[i].queryIdx == b[k].inliers[i].queryIdx &&
                        a[k].inliers[i].trainIdx == b[k].inliers[i].trainIdx)
                << where;
    }
}

TEST(Recog3D_HoughRecognizer, persistence_round_trip_is_exact)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->setMethod(RECOG3D_HOMOGRAPHY);
    rec->getHomographyVerifier()->setInlierThreshold(2.5);
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    std::vector<Detection> expected;
    rec->recognize(scene, expected);
    ASSERT_FALSE(expected.empty());
    for (const char* ext : { ".yml", ".json", ".xml", ".yml.gz", ".json.gz", ".xml.gz" })
    {
        const std::string path = cv::tempfile(ext);
        rec->save(path);
        for (int loader = 0; loader < 2; loader++)
        {
            Ptr<HoughRecognizer> back =
                loader == 0 ? Algorithm::load<HoughRecognizer>(path) : HoughRecognizer::load(path);
            ASSERT_TRUE(back) << ext;
            EXPECT_EQ(RECOG3D_HOMOGRAPHY, back->getMethod());
            EXPECT_EQ(2.5, back->getHomographyVerifier()->getInlierThreshold());
            std::vector<Detection> got;
            back->recognize(scene, got);
            expectSameDetections(expected, got, std::string(ext) + (loader ? " load()" : " Algorithm::load()"));
        }
        std::remove(path.c_str());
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

    // Corrupt, truncated and wrong-version model files.
    const std::string path = cv::tempfile(".yml");
    rec->save(path);
    std::string text;
    {
        std::ifstream in(path);
        text.assign(std::istreambuf_iterator<char>(in), std::istreambuf_iterator<char>());
    }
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

// A textured box with two visible faces rendered from two known cameras. The faces are
// two planes: H1 from one face, H2 from the other, and the 3D check must accept with the
// right relative pose.
struct BoxRender
{
    Mat image;
    Matx33d R;  // world -> camera
    Vec3d t;
};

BoxRender renderBox(const Matx33d& K, double azimuthDeg, const std::vector<Mat>& faces, uint64 backgroundSeed)
{
    BoxRender r;
    const Size size(640, 480);
    r.image = texturedImage(size, backgroundSeed);
    const double az = azimuthDeg * CV_PI / 180.;
    const Vec3d C(4.5 * std::sin(az), -1.2, -4.5 * std::cos(az));  // camera centre, looking at the origin
    const Vec3d z = -C * (1. / cv::norm(C));
    Vec3d x = Vec3d(0, 1, 0).cross(z);
    x *= 1. / cv::norm(x);
    const Vec3d y = z.cross(x);
    r.R = Matx33d(x[0], x[1], x[2], y[0], y[1], y[2], z[0], z[1], z[2]);
    r.t = -(r.R * C);
    // Cube [-1, 1]^3: face 0 at z = -1 (u along +x), face 1 at x = -1 (u along -z... +z).
    const Vec3d origin[2] = { Vec3d(-1, -1, -1), Vec3d(-1, -1, 1) };
    const Vec3d U[2] = { Vec3d(2, 0, 0), Vec3d(0, 0, -2) };
    const Vec3d V[2] = { Vec3d(0, 2, 0), Vec3d(0, 2, 0) };
    for (int f = 0; f < 2; f++)
    {
        const Mat& tex = faces[f];
        const Vec3d su = r.R * U[f] * (1. / (tex.cols - 1)), sv = r.R * V[f] * (1. / (tex.rows - 1));
        const Vec3d o = r.R * origin[f] + r.t;
        const Matx33d P = K * Matx33d(su[0], sv[0], o[0], su[1], sv[1], o[1], su[2], sv[2], o[2]);
        Mat warped, mask;
        warpPerspective(tex, warped, Mat(P), size, INTER_LINEAR);
        warpPerspective(Mat(tex.size(), CV_8U, Scalar(255)), mask, Mat(P), size, INTER_NEAREST);
        erode(mask, mask, Mat());
        warped.copyTo(r.image, mask);
    }
    return r;
}

//! The two-face box seen from -45 (training view) and -30 degrees (query), known K.
struct BoxPair
{
    Matx33d K = intrinsics(700, Size(640, 480));
    BoxRender view, query;
    BoxPair()
    {
        const std::vector<Mat> faces = { texturedImage(Size(400, 400), 21), texturedImage(Size(400, 400), 22) };
        view = renderBox(K, -45, faces, 30);
        query = renderBox(K, -30, faces, 31);
    }
    //! Relative motion view camera -> query camera: X_q = R X_v + t.
    Matx33d relativeR() const { return query.R * view.R.t(); }
    Vec3d relativeT() const { return query.t - relativeR() * view.t; }
    //! A homography3d recognizer trained on the view, and the query's features.
    Ptr<HoughRecognizer> trained(double acceptFraction, std::vector<KeyPoint>& kps, Mat& desc) const
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create();
        rec->setMethod(RECOG3D_HOMOGRAPHY_3D);
        rec->getHomographyVerifier()->setAcceptFraction(acceptFraction);
        rec->addView(view.image, "box");
        rec->train();
        rec->getDatabase()->detectAndCompute(query.image, kps, desc);
        return rec;
    }
};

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

//! What rec->save() writes, as text.
std::string savedModel(const Ptr<HoughRecognizer>& rec)
{
    const std::string path = cv::tempfile(".yml");
    rec->save(path);
    std::ifstream in(path);
    const std::string model((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
    in.close();
    std::remove(path.c_str());
    return model;
}

/** `model` (a saved recognizer) as an older build wrote it: the recognizer's format version set
to `version` and the line of `key` (a value that version lacks; empty: none) removed. */
std::string olderModel(const std::string& model, int version, const std::string& key)
{
    CV_Assert(model.find("format_version: ") < model.find("hough:"));  // the recognizer's own header comes first
    return olderFormat(model, version, key);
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

/** A RECOG3D_COMBINED candidate of `label` with every classifier's score given (NaN: not reported). */
Detection candidate(const String& label, double tiered, double lowe, double h1Inliers, double h1Accepted,
                    double strict)
{
    Detection d;
    d.view = 0;
    d.label = label;
    d.method = RECOG3D_COMBINED;
    d.classifierScores = { tiered, lowe, h1Inliers, h1Accepted, strict };
    d.score = tiered;
    return d;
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
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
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
    Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(savedModel(rec));
    EXPECT_EQ(COMBINED_H1_INLIERS, back->getOperatingClassifier());
    EXPECT_EQ(rec->getOperatingThreshold(), back->getOperatingThreshold());
    std::vector<Detection> loaded;
    back->recognize(scene, loaded);
    expectSameDetections(after, loaded, "combined, calibrated on H1's inliers");
    ASSERT_FALSE(loaded.empty());
    EXPECT_EQ(after[0].probability, loaded[0].probability);
    // A model of the previous format has a threshold on the tiers only, and loads with it.
    const std::string model = savedModel(rec);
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

    std::string model = savedModel(rec);
    const size_t affine = model.find("affine:");
    const size_t line = model.find("maxIterations:", affine);
    ASSERT_NE(std::string::npos, line);
    const size_t start = model.rfind('\n', line) + 1;
    model.insert(start, model.substr(start, line - start) + "orientationBin: -30.\n");
    const Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(model);
    EXPECT_EQ(back->getHough(), back->getAffineVerifier()->getHough());
    EXPECT_EQ(atDefault, score(back));
}

TEST(Recog3D_HoughRecognizer, calibration_survives_save_and_load)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    const RocOperatingPoint op = rec->calibrate(std::vector<Mat>{ scene, Mat(scene.size(), CV_8U, Scalar(128)) },
                                                { "box", "" }, 1.);
    EXPECT_EQ(1., op.tpr);
    const double threshold = rec->getOperatingThreshold();
    EXPECT_GT(threshold, 0.);
    EXPECT_EQ(RECOG3D_COMBINED, rec->getMethod());
    std::vector<Detection> expected;
    rec->recognize(scene, expected);
    ASSERT_FALSE(expected.empty());
    // No candidate below the box's: the threshold is the box's score, nothing below what was seen.
    EXPECT_EQ(expected[0].score, threshold);

    const std::string model = savedModel(rec);
    Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(model);
    EXPECT_EQ(threshold, back->getOperatingThreshold());
    EXPECT_EQ(RECOG3D_COMBINED, back->getMethod());
    std::vector<Detection> got;
    back->recognize(scene, got);
    expectSameDetections(expected, got, "combined, calibrated");

    // A format-1 model (before RECOG3D_COMBINED) still loads, with the default threshold.
    Ptr<HoughRecognizer> old = HoughRecognizer::loadFromString(olderModel(model, 1, "operatingThreshold"));
    EXPECT_EQ(0., old->getOperatingThreshold());
    // A file from a newer build is refused, not misread.
    EXPECT_THROW(HoughRecognizer::loadFromString(olderModel(model, 9, "")), cv::Exception);
}

/** Sibling packages: halves of blurred noise, side by side (the left half of one and the right
half of another). */
Mat package(const Mat& left, const Mat& right)
{
    Mat p;
    hconcat(left, right, p);
    return p;
}

// Two siblings in the database share their logo (the left half) and differ in their text.
// A query of one is recognized with its own label. A query of a third sibling, whose logo is
// the only thing it shares with the database, is scored below that true detection, on a few
// percent of its inliers: the logo's matches tie between the two views and fail the ratio
// test against the nearest other label (the few that pass sit by the seam, where the
// siblings' descriptors differ). The same with the training-side ratio test
// (ViewDatabase::setDistinctiveness), which is stored with the model.
TEST(Recog3D_HoughRecognizer, siblings_sharing_a_logo)
{
    const Mat logo = noiseImage(Size(120, 180), 71);
    const Mat a = package(logo, noiseImage(Size(120, 180), 72)), b = package(logo, noiseImage(Size(120, 180), 73));
    const Mat c = package(logo, noiseImage(Size(120, 180), 74));
    const Matx33d pose(0.9, 0.1, 200, -0.05, 0.95, 150, 0, 0, 1);  // affine: Lowe's model fits it exactly
    for (int method : { RECOG3D_LOWE, RECOG3D_COMBINED })
        for (double distinctiveness : { 0., 0.8 })
        {
            SCOPED_TRACE(cv::format("method %d, distinctiveness %g", method, distinctiveness));
            Ptr<HoughRecognizer> rec = HoughRecognizer::create();
            rec->setMethod(method);
            rec->getDatabase()->setDistinctiveness(distinctiveness);
            rec->addView(a, "A");
            rec->addView(b, "B");
            rec->train();
            Mat queryA = texturedImage(Size(640, 480), 75);
            pasteWarped(queryA, a, pose);
            std::vector<Detection> dets;
            rec->recognize(queryA, dets);
            ASSERT_FALSE(dets.empty());
            const Detection truth = dets[0];
            EXPECT_EQ("A", truth.label);
            EXPECT_LT(maxCornerDistance(truth.transform, pose, a.size()), 2.);
            Mat queryC = texturedImage(Size(640, 480), 75);
            pasteWarped(queryC, c, pose);
            rec->recognize(queryC, dets);
            // With the training-side test the logo's keypoints, which both database siblings hold,
            // match nothing: the third sibling gets no detection at all.
            if (distinctiveness > 0)
                EXPECT_TRUE(dets.empty());
            for (const Detection& d : dets)
            {
                std::cout << "third sibling, method " << method << ", distinctiveness " << distinctiveness << ": "
                          << d.label << ", " << d.numInliers << " inliers, score " << d.score
                          << " (the true package: " << truth.numInliers << ", " << truth.score << ")" << std::endl;
                EXPECT_LT(d.score, truth.score);
                EXPECT_LT(d.numInliers, 0.05 * truth.numInliers);
            }
            if (distinctiveness > 0)
            {
                // The training-side ratio is stored with the model, and the loaded model finds the same.
                Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(savedModel(rec));
                EXPECT_EQ(distinctiveness, back->getDatabase()->getDistinctiveness());
                for (const Mat& query : { queryA, queryC })
                {
                    std::vector<Detection> expected, again;
                    rec->recognize(query, expected);
                    back->recognize(query, again);
                    expectSameDetections(expected, again, "distinctiveness, loaded");
                }
            }
        }
}

// A chimera of two siblings (the left half of A, the right half of B) is explained by both
// views, in the same place, on about as many inliers: without the object-level ratio test
// both labels are returned, with it (0.8) the region gets none. The true package keeps its
// label with the test on.
TEST(Recog3D_HoughRecognizer, object_level_ratio_test_leaves_a_contested_region_unlabelled)
{
    const Mat p = noiseImage(Size(120, 180), 81), q = noiseImage(Size(120, 180), 82);
    const Mat r = noiseImage(Size(120, 180), 83), s = noiseImage(Size(120, 180), 84);
    const Matx33d pose(0.9, 0.1, 200, -0.05, 0.95, 150, 2e-4, 1e-4, 1);
    Mat chimera = texturedImage(Size(640, 480), 85), genuine = chimera.clone();
    pasteWarped(chimera, package(p, s), pose);
    pasteWarped(genuine, package(p, q), pose);
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    EXPECT_EQ(0., rec->getAmbiguityRatio());
    rec->addView(package(p, q), "A");
    rec->addView(package(r, s), "B");
    rec->train();
    for (int method : { RECOG3D_LOWE, RECOG3D_HOMOGRAPHY, RECOG3D_COMBINED })
    {
        rec->setMethod(method);
        rec->setAmbiguityRatio(0.);
        std::vector<Detection> dets;
        rec->recognize(chimera, dets);
        ASSERT_EQ(2u, dets.size()) << "method " << method;
        EXPECT_NE(dets[0].label, dets[1].label) << "method " << method;
        const int weaker = std::min(dets[0].numInliers, dets[1].numInliers);
        const int stronger = std::max(dets[0].numInliers, dets[1].numInliers);
        std::cout << "chimera, method " << method << ": " << dets[0].label << " " << dets[0].numInliers << ", "
                  << dets[1].label << " " << dets[1].numInliers << " inliers" << std::endl;
        ASSERT_GE(weaker, 0.8 * stronger) << "the two halves must be about as strong";
        rec->setAmbiguityRatio(0.8);
        rec->recognize(chimera, dets);
        EXPECT_TRUE(dets.empty()) << "method " << method;
        rec->recognize(genuine, dets);
        ASSERT_EQ(1u, dets.size()) << "method " << method;
        EXPECT_EQ("A", dets[0].label) << "method " << method;
        // At ratio 1 only a tie is ambiguous: the stronger half keeps its label, the weaker goes.
        std::vector<Detection> all;
        rec->setAmbiguityRatio(0.);
        rec->recognize(chimera, all);
        rec->setAmbiguityRatio(1.);
        rec->recognize(chimera, dets);
        if (weaker < stronger)
        {
            ASSERT_EQ(1u, dets.size()) << "method " << method;
            EXPECT_EQ(all[0].numInliers > all[1].numInliers ? all[0].label : all[1].label, dets[0].label);
        }
        else
            EXPECT_TRUE(dets.empty()) << "method " << method;
    }
    EXPECT_THROW(rec->setAmbiguityRatio(-0.1), cv::Exception);
    EXPECT_THROW(rec->setAmbiguityRatio(1.5), cv::Exception);
    EXPECT_THROW(rec->setAmbiguityRatio(std::numeric_limits<double>::quiet_NaN()), cv::Exception);

    // The ratio is stored with the model; a format-3 model (without it) loads with the test off.
    rec->setAmbiguityRatio(0.8);
    const std::string model = savedModel(rec);
    EXPECT_EQ(0.8, HoughRecognizer::loadFromString(model)->getAmbiguityRatio());
    EXPECT_EQ(0., HoughRecognizer::loadFromString(olderModel(model, 3, "ambiguityRatio"))->getAmbiguityRatio());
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

// A trained recognizer is documented thread-safe for recognize*(): 8 threads x 200
// queries must give exactly the serial results. RECOG3D_TEST_OPENCV_THREADS, when set,
// is passed to cv::setNumThreads() first: scripts/sanitize.sh sets 0 under
// ThreadSanitizer, which cannot see the synchronisation of Debian's (uninstrumented)
// TBB inside OpenCV and would report OpenCV's own worker threads.
//! cv::setNumThreads($RECOG3D_TEST_OPENCV_THREADS), when set, for the scope of a concurrency test.
struct TestThreads
{
    const int saved = getNumThreads();
    TestThreads()
    {
        if (const char* n = getenv("RECOG3D_TEST_OPENCV_THREADS"))
            setNumThreads(atoi(n));
    }
    ~TestThreads() { setNumThreads(saved); }
};

TEST(Recog3D_HoughRecognizer, concurrent_queries_match_the_serial_run)
{
    const TestThreads threadsForTheTest;
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->addView(texturedImage(Size(240, 180), 1), "texture");
    rec->train();
    const Mat scene = imread(scenePath, IMREAD_GRAYSCALE);
    Mat rotated;
    rotate(scene, rotated, ROTATE_90_CLOCKWISE);
    const Mat queries[3] = { scene, rotated, texturedImage(Size(320, 240), 9) };
    std::vector<KeyPoint> kps[3];
    Mat desc[3];
    std::vector<Detection> serial[3];
    for (int q = 0; q < 3; q++)
    {
        rec->getDatabase()->detectAndCompute(queries[q], kps[q], desc[q]);
        rec->recognizeFeatures(kps[q], desc[q], queries[q].size(), serial[q]);
    }
    ASSERT_FALSE(serial[0].empty());
    ASSERT_FALSE(serial[1].empty());
    const int threads = 8, perThread = 200;
    std::vector<std::vector<Detection> > results(threads * perThread);
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; t++)
        pool.emplace_back([&, t]() {
            for (int i = 0; i < perThread; i++)
            {
                const int q = (t + i) % 3;
                rec->recognizeFeatures(kps[q], desc[q], queries[q].size(), results[t * perThread + i]);
            }
        });
    for (std::thread& th : pool)
        th.join();
    for (int t = 0; t < threads; t++)
        for (int i = 0; i < perThread; i++)
            expectSameDetections(serial[(t + i) % 3], results[t * perThread + i],
                                 "thread " + std::to_string(t) + " query " + std::to_string(i));
}

//! `rec`'s detections on `images` from `threads` threads at once, each image `rounds` times
//! per thread through recognize(image), compared with the serial run.
void expectConcurrentRecognizeIsSerial(const Ptr<HoughRecognizer>& rec, const std::vector<Mat>& images, int threads,
                                       int rounds, const std::string& what)
{
    std::vector<std::vector<Detection> > serial(images.size());
    for (size_t q = 0; q < images.size(); q++)
        rec->recognize(images[q], serial[q]);
    std::vector<std::vector<Detection> > results(threads * rounds * images.size());
    std::vector<std::thread> pool;
    for (int t = 0; t < threads; t++)
        pool.emplace_back([&, t]() {
            for (size_t i = 0; i < rounds * images.size(); i++)
                rec->recognize(images[(t + i) % images.size()], results[t * rounds * images.size() + i]);
        });
    for (std::thread& th : pool)
        th.join();
    for (int t = 0; t < threads; t++)
        for (size_t i = 0; i < rounds * images.size(); i++)
            expectSameDetections(serial[(t + i) % images.size()], results[t * rounds * images.size() + i],
                                 what + ", thread " + std::to_string(t) + " query " + std::to_string(i));
}

// A whole model round trip: both 3D methods, global and per-view K, a parameter off its
// default in every stage, a detector off its defaults (which the caller passes back: SIFT
// stores no parameters). The detections are the same bit for bit, F and pose included.
TEST(Recog3D_HoughRecognizer, full_model_round_trip_keeps_geometry_and_pose)
{
    const BoxPair box;
    for (int method : { RECOG3D_HOMOGRAPHY_3D, RECOG3D_COMBINED })
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create(SIFT::create(0, 4, 0.035));
        rec->setMethod(method);
        rec->setMaxClusters(150);
        rec->getDatabase()->setRatio(0.78);
        rec->getHough()->setMaxBinsPerView(150000);
        rec->getAffineVerifier()->setMaxIterations(12);
        rec->getHomographyVerifier()->setAcceptFraction(0.95);
        rec->getHomographyVerifier()->setRestartSupport(45);
        rec->getTwoPlane()->setMaskRadius(rec->getTwoPlane()->getMaskRadius() + 1);
        rec->addView(box.view.image, "box");
        rec->addView(texturedImage(Size(320, 240), 12), "texture");
        rec->train();
        rec->setIntrinsics(box.K);
        rec->setViewIntrinsics(0, box.K);
        std::vector<Detection> expected;
        rec->recognize(box.query.image, expected);
        ASSERT_FALSE(expected.empty());
        ASSERT_TRUE(expected[0].has3D);
        ASSERT_TRUE(expected[0].geometry.hasPose);
        const std::string path = cv::tempfile(".yml.gz");
        rec->save(path);
        const Ptr<HoughRecognizer> back = HoughRecognizer::load(path, SIFT::create(0, 4, 0.035));
        std::remove(path.c_str());
        EXPECT_EQ(0.78, back->getDatabase()->getRatio());
        EXPECT_EQ(150000, back->getHough()->getMaxBinsPerView());
        EXPECT_EQ(12, back->getAffineVerifier()->getMaxIterations());
        EXPECT_EQ(45, back->getHomographyVerifier()->getRestartSupport());
        std::vector<Detection> got;
        back->recognize(box.query.image, got);
        expectSameDetections(expected, got, "method " + std::to_string(method));
        // The per-view K alone gives the pose too (the query's K is the view's then).
        Ptr<HoughRecognizer> viewOnly = HoughRecognizer::create(SIFT::create(0, 4, 0.035));
        viewOnly->setMethod(method);
        viewOnly->getHomographyVerifier()->setAcceptFraction(0.95);
        viewOnly->addView(box.view.image, "box");
        viewOnly->train();
        viewOnly->setViewIntrinsics(0, box.K);
        const std::string viewOnlyPath = cv::tempfile(".yml");
        viewOnly->save(viewOnlyPath);
        got.clear();
        HoughRecognizer::load(viewOnlyPath, SIFT::create(0, 4, 0.035))->recognize(box.query.image, got);
        std::remove(viewOnlyPath.c_str());
        ASSERT_FALSE(got.empty());
        EXPECT_TRUE(got[0].geometry.hasPose) << "method " << method;
    }
}

// recognize(image) from several threads with intrinsics set: the same detections, F and
// pose as the serial run.
TEST(Recog3D_HoughRecognizer, concurrent_recognize_with_intrinsics_matches_the_serial_run)
{
    const TestThreads threadsForTheTest;
    const BoxPair box;
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->getHomographyVerifier()->setAcceptFraction(0.95);
    rec->addView(box.view.image, "box");
    rec->addView(texturedImage(Size(320, 240), 13), "texture");
    rec->train();
    rec->setIntrinsics(box.K);
    std::vector<Detection> first;
    rec->recognize(box.query.image, first);
    ASSERT_FALSE(first.empty());
    ASSERT_TRUE(first[0].geometry.hasPose);
    expectConcurrentRecognizeIsSerial(rec, { box.query.image, texturedImage(Size(320, 240), 14) }, 4, 2,
                                      "combined with intrinsics");
}

/** A matcher class that promises no thread safety: it counts the knnMatch() calls that
overlap. The database must call it one query at a time. */
class OverlapCountingMatcher CV_FINAL : public BFMatcher
{
public:
    OverlapCountingMatcher(const std::shared_ptr<std::atomic<int> >& active, const std::shared_ptr<std::atomic<int> >& overlaps)
        : BFMatcher(NORM_L2), active_(active), overlaps_(overlaps)
    {
    }
    Ptr<DescriptorMatcher> clone(bool emptyTrainData) const CV_OVERRIDE
    {
        Ptr<OverlapCountingMatcher> m = makePtr<OverlapCountingMatcher>(active_, overlaps_);
        if (!emptyTrainData)
            m->add(getTrainDescriptors());
        return m;
    }

protected:
    void knnMatchImpl(InputArray query, std::vector<std::vector<DMatch> >& matches, int k, InputArrayOfArrays masks,
                      bool compact) CV_OVERRIDE
    {
        if (active_->fetch_add(1) > 0)
            overlaps_->fetch_add(1);
        std::this_thread::sleep_for(std::chrono::milliseconds(2));
        BFMatcher::knnMatchImpl(query, matches, k, masks, compact);
        active_->fetch_sub(1);
    }

private:
    std::shared_ptr<std::atomic<int> > active_, overlaps_;
};

// The thread-safety promise holds for every matcher path: the binary default (ORB), a
// user's FlannBasedMatcher and BFMatcher, and a matcher class of the user's own, which is
// called under a lock.
TEST(Recog3D_HoughRecognizer, concurrent_queries_with_every_matcher_kind)
{
    const TestThreads threadsForTheTest;
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE), scene = imread(scenePath, IMREAD_GRAYSCALE);
    const std::shared_ptr<std::atomic<int> > active = std::make_shared<std::atomic<int> >(0),
                                             overlaps = std::make_shared<std::atomic<int> >(0);
    const struct
    {
        const char* what;
        Ptr<Feature2D> features;
        Ptr<DescriptorMatcher> matcher;
    } kinds[] = {
        { "ORB, default binary matcher", ORB::create(1500), Ptr<DescriptorMatcher>() },
        { "SIFT, FlannBasedMatcher", SIFT::create(), FlannBasedMatcher::create() },
        { "SIFT, BFMatcher", SIFT::create(), BFMatcher::create(NORM_L2) },
        { "SIFT, a matcher class of the user's", SIFT::create(), makePtr<OverlapCountingMatcher>(active, overlaps) },
    };
    for (const auto& kind : kinds)
    {
        Ptr<HoughRecognizer> rec = HoughRecognizer::create(kind.features, kind.matcher);
        rec->addView(box, "box");
        rec->train();
        std::vector<Detection> dets;
        rec->recognize(scene, dets);
        ASSERT_FALSE(dets.empty()) << kind.what;
        EXPECT_EQ("box", dets[0].label) << kind.what;
        expectConcurrentRecognizeIsSerial(rec, { scene }, 4, 2, kind.what);
    }
    EXPECT_EQ(0, overlaps->load());
    EXPECT_EQ(0, active->load());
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
        std::remove(path.c_str());
        const Mat stored = back->getDatabase()->getViewDescriptors(0);
        ASSERT_EQ(CV_8U, stored.type()) << name;
        EXPECT_EQ(0., cv::norm(stored, rec->getDatabase()->getViewDescriptors(0), NORM_INF)) << name;
        std::vector<Detection> again;
        back->recognize(scene, again);
        expectSameDetections(dets, again, name + " after save and load");
    }
}

}} // namespace
