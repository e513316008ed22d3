// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"

namespace opencv_test { namespace {

using namespace recog3d_test;

Mat row(float a, float b)
{
    Mat m = Mat::zeros(1, 8, CV_32F);
    m.at<float>(0) = a;
    m.at<float>(1) = b;
    return m;
}

std::vector<KeyPoint> oneKeypoint() { return { KeyPoint(5.f, 5.f, 4.f) }; }

/** Adds a view of `descriptor` and two distant descriptors of its own (the n-th view's):
OpenCV 4.6's BFMatcher returns no more neighbours than its largest training image has rows, so
one-row views would leave it one neighbour and nothing to compare with. */
void addViewWithFillers(ViewDatabase& db, const Mat& descriptor, const String& label)
{
    const int n = db.getNumViews();
    Mat rows = descriptor.clone();
    for (int k = 0; k < 2; k++)
        rows.push_back(row(100.f + 30.f * (2 * n + k), -100.f));
    db.addViewFeatures({ KeyPoint(5.f, 5.f, 4.f), KeyPoint(1.f, 1.f, 4.f), KeyPoint(8.f, 2.f, 4.f) }, rows, label,
                       Size(10, 10));
}

//! Views: object A's descriptor, a near-duplicate of it labelled `secondLabel`, and a distant one of B.
Ptr<ViewDatabase> threeViews(const Ptr<DescriptorMatcher>& matcher, const String& secondLabel)
{
    Ptr<ViewDatabase> db = ViewDatabase::create(Ptr<Feature2D>(), matcher);
    addViewWithFillers(*db, row(10.f, 0.f), "A");
    addViewWithFillers(*db, row(10.f, 0.1f), secondLabel);
    addViewWithFillers(*db, row(0.f, 10.f), "B");
    db->train();
    return db;
}

// Two views of object A hold nearly the same descriptor; object B holds a distant one.
// The plain ratio test (1st vs 2nd neighbour) would reject the query's match; the
// other-label test compares with B and keeps it.
TEST(Recog3D_ViewDatabase, ratio_test_uses_nearest_other_label)
{
    for (int brute = 0; brute < 2; brute++)
    {
        Ptr<ViewDatabase> db = threeViews(brute ? Ptr<DescriptorMatcher>(BFMatcher::create(NORM_L2))
                                                : Ptr<DescriptorMatcher>(), "A");
        std::vector<DMatch> matches;
        db->match(row(9.9f, 0.05f), matches);
        ASSERT_EQ(1u, matches.size());
        EXPECT_TRUE(matches[0].imgIdx == 0 || matches[0].imgIdx == 1);
        EXPECT_EQ(0, matches[0].trainIdx);
        EXPECT_EQ(0, matches[0].queryIdx);
    }
    // The same near-duplicate under another label is evidence against the match.
    for (int brute = 0; brute < 2; brute++)
    {
        std::vector<DMatch> matches;
        threeViews(brute ? Ptr<DescriptorMatcher>(BFMatcher::create(NORM_L2)) : Ptr<DescriptorMatcher>(), "C")
            ->match(row(9.9f, 0.05f), matches);
        EXPECT_TRUE(matches.empty()) << "brute " << brute;
    }
}

// Two look-alike objects, A and C, hold nearly the same descriptor, B a distant one. One match
// per keypoint (the default) drops the query's: C is as near as A. With two labels per
// keypoint, A's and C's nearest are both kept, each tested against B (the third label); with
// three, B's too, tested against the neighbour after it (a distant filler).
TEST(Recog3D_ViewDatabase, labels_per_keypoint_keeps_the_nearest_of_each_label)
{
    for (int brute = 0; brute < 2; brute++)
    {
        Ptr<ViewDatabase> db =
            threeViews(brute ? Ptr<DescriptorMatcher>(BFMatcher::create(NORM_L2)) : Ptr<DescriptorMatcher>(), "C");
        EXPECT_EQ(1, db->getLabelsPerKeypoint());
        std::vector<DMatch> matches;
        const Mat query = row(9.9f, 0.04f);
        for (int n = 1; n <= 3; n++)
        {
            db->setLabelsPerKeypoint(n);
            db->match(query, matches);
            ASSERT_EQ((size_t)(n == 1 ? 0 : n), matches.size()) << "brute " << brute << ", n " << n;
            for (size_t k = 0; k < matches.size(); k++)
            {
                EXPECT_EQ((int)(k == 0 ? 0 : k == 1 ? 1 : 2), matches[k].imgIdx) << "nearest first, one per label";
                EXPECT_EQ(0, matches[k].trainIdx);
                EXPECT_EQ(0, matches[k].queryIdx);
            }
        }
        // Halfway between the look-alikes and B, nothing passes at n 2: label 3 (B) is as near.
        db->setLabelsPerKeypoint(2);
        db->match(row(5.f, 5.f), matches);
        EXPECT_TRUE(matches.empty()) << "brute " << brute;
    }
    Ptr<ViewDatabase> db = ViewDatabase::create();
    EXPECT_THROW(db->setLabelsPerKeypoint(0), cv::Exception);
    EXPECT_THROW(db->setLabelsPerKeypoint(101), cv::Exception);  // k = 3n would grow without bound
    EXPECT_THROW(db->setLabelsPerKeypoint(std::numeric_limits<int>::max()), cv::Exception);
    db->setLabelsPerKeypoint(2);
    const std::string text = yamlOf(db);
    EXPECT_EQ(2, readYaml(text, ViewDatabase::create())->getLabelsPerKeypoint());
    EXPECT_EQ(1, readYaml(olderFormat(text, 5, "labelsPerKeypoint"), ViewDatabase::create())->getLabelsPerKeypoint());
    EXPECT_THROW(readYaml(text.substr(0, text.find("labelsPerKeypoint")) + "labelsPerKeypoint: 0" +
                              text.substr(text.find('\n', text.find("labelsPerKeypoint"))),
                          ViewDatabase::create()),
                 cv::Exception);
}

// Each query row fetches k neighbours, so a corrupt model's knn of millions would fetch every
// training descriptor per query keypoint: the setter, create() and read() refuse it.
TEST(Recog3D_ViewDatabase, knn_is_bounded_at_set_create_and_read)
{
    Ptr<ViewDatabase> db = ViewDatabase::create();
    EXPECT_THROW(db->setKnn(1), cv::Exception);
    EXPECT_THROW(db->setKnn(301), cv::Exception);
    EXPECT_THROW(db->setKnn(std::numeric_limits<int>::max()), cv::Exception);
    EXPECT_THROW(ViewDatabase::create(Ptr<Feature2D>(), Ptr<DescriptorMatcher>(), 0.8, 1000000), cv::Exception);
    db->setKnn(300);
    const std::string text = yamlOf(db);
    EXPECT_EQ(300, readYaml(text, ViewDatabase::create())->getKnn());
    const size_t at = text.find("knn:");
    ASSERT_NE(std::string::npos, at);
    const std::string corrupt = text.substr(0, at) + "knn: 2000000000" + text.substr(text.find('\n', at));
    Ptr<ViewDatabase> back = ViewDatabase::create();
    EXPECT_THROW(readYaml(corrupt, back), cv::Exception);
    EXPECT_EQ(6, back->getKnn());  // a refused read leaves the database as it was
}

// The training-side ratio test. A's keypoint has B's at distance 1; a query 0.9 from A (and
// 1.9 from B) passes the query's ratio test (0.9 < 0.8 x 1.9) but, with distinctiveness 0.8,
// not the keypoint's own (0.9 >= 0.8 x 1): A's keypoint is about as close to another product
// as the query is to it. Closer queries still match, and so does everything at 1.
TEST(Recog3D_ViewDatabase, distinctiveness_drops_matches_to_keypoints_another_label_shares)
{
    for (int brute = 0; brute < 2; brute++)
    {
        Ptr<ViewDatabase> db =
            ViewDatabase::create(Ptr<Feature2D>(), brute ? Ptr<DescriptorMatcher>(BFMatcher::create(NORM_L2))
                                                         : Ptr<DescriptorMatcher>());
        EXPECT_EQ(0., db->getDistinctiveness());
        addViewWithFillers(*db, row(10.f, 0.f), "A");
        addViewWithFillers(*db, row(11.f, 0.f), "B");
        addViewWithFillers(*db, row(0.f, 10.f), "C");
        db->train();
        Mat queries;
        vconcat(row(9.1f, 0.f), row(9.5f, 0.f), queries);
        std::vector<DMatch> matches;
        db->match(queries, matches);
        ASSERT_EQ(2u, matches.size()) << "off, brute " << brute;
        for (double d : { 0.8, 1. })
        {
            db->setDistinctiveness(d);
            EXPECT_FALSE(db->isTrained());
            EXPECT_THROW(db->match(queries, matches), cv::Exception) << "train() computes the distances";
            db->train();
            db->match(queries, matches);
            ASSERT_EQ(d == 1. ? 2u : 1u, matches.size()) << "distinctiveness " << d << ", brute " << brute;
            EXPECT_EQ(d == 1. ? 0 : 1, matches[0].queryIdx);
            EXPECT_EQ(0, matches[0].imgIdx);
        }
    }
    // One label: no other label to be confused with, nothing is dropped.
    Ptr<ViewDatabase> db = ViewDatabase::create();
    db->setDistinctiveness(0.5);
    db->addViewFeatures(oneKeypoint(), row(10.f, 0.f), "A", Size(10, 10));
    db->addViewFeatures(oneKeypoint(), row(11.f, 0.f), "A", Size(10, 10));
    db->train();
    std::vector<DMatch> matches;
    db->match(row(9.1f, 0.f), matches);
    EXPECT_EQ(1u, matches.size());
    for (double bad : { -0.1, 1.5, std::numeric_limits<double>::quiet_NaN() })
        EXPECT_THROW(db->setDistinctiveness(bad), cv::Exception);
    EXPECT_EQ(0.5, db->getDistinctiveness());
}

TEST(Recog3D_ViewDatabase, float_and_binary_descriptors)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE), scene = imread(scenePath, IMREAD_GRAYSCALE);
    for (int binary = 0; binary < 2; binary++)
    {
        Ptr<ViewDatabase> db = binary ? ViewDatabase::create(ORB::create(2000)) : ViewDatabase::create();
        db->addView(box, "box");
        db->train();
        std::vector<KeyPoint> kps;
        Mat desc;
        db->detectAndCompute(scene, kps, desc);
        EXPECT_EQ(binary ? CV_8U : CV_32F, desc.type());
        std::vector<DMatch> matches;
        db->match(desc, matches);
        EXPECT_GT(matches.size(), 20u) << (binary ? "ORB" : "SIFT");
        for (const DMatch& m : matches)
        {
            ASSERT_EQ(0, m.imgIdx);
            ASSERT_LT(m.trainIdx, (int)db->getViewKeypoints(0).size());
        }
    }
}

// The default float matcher is a kd-tree the database builds on its own copy of the
// descriptors. It must return exactly what a FlannBasedMatcher with the same index and
// search parameters returns (the matcher OpenCV users would write), view by view and
// neighbour by neighbour; and each view's descriptors stay readable and unchanged.
TEST(Recog3D_ViewDatabase, default_kd_tree_matches_flann_based_matcher)
{
    RNG rng(21);
    std::vector<std::vector<KeyPoint> > kps(5);
    std::vector<Mat> desc(5);
    for (int v = 0; v < 5; v++)
    {
        const int n = 150 + 40 * v;
        desc[v].create(n, 128, CV_32F);
        rng.fill(desc[v], RNG::UNIFORM, 0, 60);
        for (int i = 0; i < n; i++)
            kps[v].push_back(KeyPoint(rng.uniform(0.f, 300.f), rng.uniform(0.f, 200.f), 4.f));
    }
    Mat query(400, 128, CV_32F);
    for (int i = 0; i < query.rows; i++)
    {
        // Most queries are noisy copies of a view's descriptor, the rest random.
        const int v = i % 5;
        if (i % 4 == 3)
            rng.fill(query.row(i), RNG::UNIFORM, 0, 60);
        else
        {
            Mat noise(1, 128, CV_32F);
            rng.fill(noise, RNG::NORMAL, 0, 3);
            query.row(i) = desc[v].row(i % desc[v].rows) + noise;
        }
    }
    // Modes: the kd-tree (its blocks of query rows searched in parallel), FlannBasedMatcher,
    // the kd-tree on one thread.
    std::vector<DMatch> result[3];
    const int threads = getNumThreads();
    for (int mode = 0; mode < 3; mode++)
    {
        setNumThreads(mode == 2 ? 1 : threads);
        Ptr<DescriptorMatcher> flann;
        if (mode == 1)
            flann = makePtr<FlannBasedMatcher>(makePtr<flann::KDTreeIndexParams>(4), makePtr<flann::SearchParams>(64));
        // Ratio 1 keeps nearly every query's best neighbour, including the random
        // queries', where an approximate search is most likely to differ.
        Ptr<ViewDatabase> db = ViewDatabase::create(Ptr<Feature2D>(), flann, 1.);
        for (int v = 0; v < 5; v++)
            db->addViewFeatures(kps[v], desc[v], v < 3 ? "A" : "B", Size(300, 200));
        db->train();
        EXPECT_EQ(mode != 1, db->getMatcher().empty());
        for (int v = 0; v < 5; v++)
            EXPECT_EQ(0., cv::norm(desc[v], db->getViewDescriptors(v), NORM_INF)) << "view " << v;
        db->match(query, result[mode]);
    }
    setNumThreads(threads);
    ASSERT_GT(result[0].size(), 390u);
    for (int mode = 1; mode < 3; mode++)
    {
        ASSERT_EQ(result[mode].size(), result[0].size()) << "mode " << mode;
        for (size_t i = 0; i < result[0].size(); i++)
        {
            const DMatch &a = result[0][i], &b = result[mode][i];
            ASSERT_TRUE(a.queryIdx == b.queryIdx && a.trainIdx == b.trainIdx && a.imgIdx == b.imgIdx &&
                        a.distance == b.distance)
                << "mode " << mode << ", match " << i << ": " << a.queryIdx << "/" << a.trainIdx << "/" << a.imgIdx
                << "/" << a.distance << " vs " << b.queryIdx << "/" << b.trainIdx << "/" << b.imgIdx << "/"
                << b.distance;
        }
    }
}

TEST(Recog3D_ViewDatabase, bad_input)
{
    Ptr<ViewDatabase> db = ViewDatabase::create();
    std::vector<DMatch> matches;
    EXPECT_THROW(db->match(row(1, 1), matches), cv::Exception);  // not trained
    EXPECT_THROW(db->addView(Mat(), "x"), cv::Exception);
    EXPECT_THROW(db->addView(Mat(20, 20, CV_16U, Scalar(7)), "x"), cv::Exception);
    EXPECT_THROW(db->addView(Mat(20, 20, CV_32F, Scalar(0.5)), "x"), cv::Exception);
    EXPECT_THROW(db->addView(Mat(20, 20, CV_8UC2, Scalar(7)), "x"), cv::Exception);
    EXPECT_THROW(db->addViewFeatures({ KeyPoint(std::numeric_limits<float>::quiet_NaN(), 1.f, 2.f) }, row(1, 1), "x",
                                     Size(5, 5)),
                 cv::Exception);
    EXPECT_THROW(db->addViewFeatures({ KeyPoint(1.f, 1.f, 2.f), KeyPoint(2.f, 2.f, 2.f) }, row(1, 1), "x", Size(5, 5)),
                 cv::Exception);
    Mat nanRow = row(1, 1);
    nanRow.at<float>(3) = std::numeric_limits<float>::quiet_NaN();
    EXPECT_THROW(db->addViewFeatures(oneKeypoint(), nanRow, "x", Size(5, 5)), cv::Exception);
    // An image without texture gives a view without keypoints, which simply never matches.
    EXPECT_EQ(0, db->addView(Mat(64, 64, CV_8UC1, Scalar(128)), "flat"));
    db->addViewFeatures(oneKeypoint(), row(1, 1), "x", Size(5, 5));
    db->train();
    db->match(Mat(), matches);
    EXPECT_TRUE(matches.empty());
    EXPECT_THROW(db->match(Mat::zeros(1, 8, CV_8U), matches), cv::Exception);   // wrong type
    EXPECT_THROW(db->match(Mat::zeros(1, 16, CV_32F), matches), cv::Exception);  // wrong width
    EXPECT_THROW(db->getLabel(5), cv::Exception);
}

// ORB with WTA_K 3 or 4 compares descriptors with NORM_HAMMING2, and the default matcher
// takes the detector's norm. The two norms disagree here on the nearest view: q differs
// from A in 3 bits (3 bit pairs), from B in 4 bits (2 bit pairs).
TEST(Recog3D_ViewDatabase, binary_default_matcher_uses_the_detectors_norm)
{
    const Mat q(1, 32, CV_8U, Scalar(0));
    Mat a = q.clone(), b = q.clone();
    a.at<uchar>(0, 0) = 0x15;
    b.at<uchar>(0, 0) = 0x0F;
    for (int wta : { 2, 3 })
    {
        Ptr<ViewDatabase> db = ViewDatabase::create(ORB::create(500, 1.2f, 8, 31, 0, wta));
        db->addViewFeatures(oneKeypoint(), a, "A", Size(10, 10));
        db->addViewFeatures(oneKeypoint(), b, "B", Size(10, 10));
        db->train();
        std::vector<DMatch> matches;
        db->match(q, matches);
        ASSERT_EQ(1u, matches.size()) << "WTA_K " << wta;
        EXPECT_EQ(wta == 2 ? 0 : 1, matches[0].imgIdx) << "WTA_K " << wta;
        EXPECT_EQ(wta == 2 ? 3.f : 2.f, matches[0].distance) << "WTA_K " << wta;
    }
}

TEST(Recog3D_ViewDatabase, persistence_round_trip)
{
    Ptr<ViewDatabase> db = ViewDatabase::create(Ptr<Feature2D>(), Ptr<DescriptorMatcher>(), 0.7, 5);
    db->addViewFeatures(oneKeypoint(), row(10.f, 0.f), "A", Size(10, 12));
    db->addViewFeatures({ KeyPoint(1.f, 2.f, 3.f, 45.f), KeyPoint(4.f, 5.f, 6.f, 90.f) },
                        Mat((Mat_<float>(2, 8) << 0, 10, 0, 0, 0, 0, 0, 0, 3, 3, 3, 0, 0, 0, 0, 0)), "B", Size(20, 30));
    Ptr<ViewDatabase> back = throughFileStorage(db, ViewDatabase::create());
    ASSERT_EQ(2, back->getNumViews());
    EXPECT_EQ("B", back->getLabel(1));
    EXPECT_EQ(Size(20, 30), back->getViewSize(1));
    EXPECT_DOUBLE_EQ(0.7, back->getRatio());
    EXPECT_EQ(5, back->getKnn());
    EXPECT_EQ(0., cv::norm(back->getViewDescriptors(1), db->getViewDescriptors(1), NORM_INF));
    EXPECT_FLOAT_EQ(45.f, back->getViewKeypoints(1)[0].angle);
    EXPECT_EQ(0., back->getDistinctiveness());

    // The training-side ratio is stored; a format-2 model (without it) loads with it off.
    db->setDistinctiveness(0.75);
    const std::string text = yamlOf(db);
    ASSERT_NE(std::string::npos, text.find("format_version: 7"));
    EXPECT_EQ(0.75, readYaml(text, back)->getDistinctiveness());
    EXPECT_EQ(0., readYaml(olderFormat(text, 2, "distinctiveness"), back)->getDistinctiveness());

    // A view without features (its descriptors an empty matrix) in each format.
    db->addViewFeatures({}, Mat(), "empty", Size(8, 8));
    for (const char* ext : { ".yml", ".xml", ".json" })
    {
        FileStorage out(ext, FileStorage::WRITE | FileStorage::MEMORY);
        db->write(out);
        FileStorage in(out.releaseAndGetString(), FileStorage::READ | FileStorage::MEMORY);
        back->read(in.root());
        ASSERT_EQ(3, back->getNumViews()) << ext;
        EXPECT_TRUE(back->getViewDescriptors(2).empty()) << ext;
    }

    // A removed view stays removed; a format-3 model (no index keys) loads with the default index.
    db->removeView(0);
    readYaml(yamlOf(db), back);
    EXPECT_TRUE(back->isViewRemoved(0));
    EXPECT_FALSE(back->isViewRemoved(1));
    EXPECT_TRUE(back->getViewKeypoints(0).empty());
    const std::string format3 = olderFormat(olderFormat(text, 3, "indexDescription"), 3, "indexParameters");
    EXPECT_EQ("", readYaml(format3, back)->getIndex());
    EXPECT_EQ(2, back->getNumViews());
}


// The keypoint cap keeps the strongest keypoints of an image and their descriptor rows.
TEST(Recog3D_ViewDatabase, keypoint_cap_keeps_the_strongest)
{
    const Mat image = texturedImage(Size(320, 240), 5);
    Ptr<ViewDatabase> all = ViewDatabase::create(), capped = ViewDatabase::create();
    EXPECT_EQ(100000, all->getMaxKeypoints());
    all->setMaxKeypoints(0);
    capped->setMaxKeypoints(50);
    std::vector<KeyPoint> kAll, kCap;
    Mat dAll, dCap;
    all->detectAndCompute(image, kAll, dAll);
    capped->detectAndCompute(image, kCap, dCap);
    ASSERT_GT(kAll.size(), 100u);
    ASSERT_EQ(50u, kCap.size());
    ASSERT_EQ(50, dCap.rows);
    std::vector<float> responses;
    for (const KeyPoint& k : kAll)
        responses.push_back(k.response);
    std::sort(responses.rbegin(), responses.rend());
    for (size_t i = 0; i < kCap.size(); i++)
    {
        EXPECT_GE(kCap[i].response, responses[49]);
        // The same keypoint and descriptor as in the uncapped run.
        size_t j = 0;
        while (j < kAll.size() && !(kAll[j].pt == kCap[i].pt && kAll[j].size == kCap[i].size && kAll[j].angle == kCap[i].angle))
            j++;
        ASSERT_LT(j, kAll.size());
        EXPECT_EQ(0., cv::norm(dAll.row((int)j), dCap.row((int)i), NORM_INF));
    }
    EXPECT_EQ(0, capped->addViewFeatures(kAll, dAll, "v", image.size()));
    EXPECT_EQ(50u, capped->getViewKeypoints(0).size());
    EXPECT_THROW(capped->setMaxKeypoints(-1), cv::Exception);
    // Persisted.
    EXPECT_EQ(50, throughFileStorage(capped, ViewDatabase::create())->getMaxKeypoints());
}

}} // namespace
