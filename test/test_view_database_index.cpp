// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// The FAISS index engines of ViewDatabase. A build without FAISS refuses every engine
// but the default, which each test checks before it returns.
#include "test_precomp.hpp"
#include "test_synthetic.hpp"

#include <opencv2/core/hal/hal.hpp>

namespace opencv_test { namespace {

using namespace recog3d_test;

//! True when this build has FAISS; else checks that a FAISS engine is refused as documented.
bool haveFaissEngine()
{
    return setFaissIndex(*ViewDatabase::create(), "Flat");
}

//! Five views of random float descriptors (labels A, A, A, B, B) and queries: noisy copies
//! of the views' descriptors, and every fourth one random.
struct RandomViews
{
    std::vector<std::vector<KeyPoint> > keypoints;
    std::vector<Mat> descriptors;
    Mat query;

    explicit RandomViews(int views = 5)
    {
        RNG rng(31);
        for (int v = 0; v < views; v++)
        {
            const int n = 150 + 40 * v;
            Mat d(n, 128, CV_32F);
            rng.fill(d, RNG::UNIFORM, 0, 60);
            std::vector<KeyPoint> k;
            for (int i = 0; i < n; i++)
                k.push_back(KeyPoint(rng.uniform(0.f, 300.f), rng.uniform(0.f, 200.f), 4.f));
            keypoints.push_back(k);
            descriptors.push_back(d);
        }
        query.create(400, 128, CV_32F);
        for (int i = 0; i < query.rows; i++)
        {
            const Mat& d = descriptors[i % views];
            if (i % 4 == 3)
                rng.fill(query.row(i), RNG::UNIFORM, 0, 60);
            else
            {
                Mat noise(1, 128, CV_32F);
                rng.fill(noise, RNG::NORMAL, 0, 3);
                query.row(i) = d.row(i % d.rows) + noise;
            }
        }
    }

    void addTo(ViewDatabase& db, int first = 0, int end = -1) const
    {
        for (int v = first; v < (end < 0 ? (int)descriptors.size() : end); v++)
            db.addViewFeatures(keypoints[v], descriptors[v], v < 3 ? "A" : "B", Size(300, 200));
    }
};

//! The matches of `a` and `b` are the same neighbours, with distances equal to `tolerance`.
void expectSameMatches(const std::vector<DMatch>& a, const std::vector<DMatch>& b, float tolerance, const char* what)
{
    ASSERT_EQ(a.size(), b.size()) << what;
    for (size_t i = 0; i < a.size(); i++)
    {
        ASSERT_TRUE(a[i].queryIdx == b[i].queryIdx && a[i].trainIdx == b[i].trainIdx && a[i].imgIdx == b[i].imgIdx)
            << what << ", match " << i << ": " << a[i].queryIdx << "/" << a[i].trainIdx << "/" << a[i].imgIdx
            << " vs " << b[i].queryIdx << "/" << b[i].trainIdx << "/" << b[i].imgIdx;
        ASSERT_NEAR(a[i].distance, b[i].distance, tolerance) << what << ", match " << i;
    }
}

std::vector<DMatch> matchesOf(const ViewDatabase& db, const Mat& query)
{
    std::vector<DMatch> m;
    db.match(query, m);
    return m;
}

//! 4000 descriptors drawn as the views' are, to train an index apart from them (64 lists).
Mat genericSample()
{
    Mat sample(4000, 128, CV_32F);
    RNG(7).fill(sample, RNG::UNIFORM, 0, 60);
    return sample;
}

//! A trained database of the views on the exact engine, "Flat".
Ptr<ViewDatabase> exactDatabaseOf(const RandomViews& views)
{
    Ptr<ViewDatabase> flat = ViewDatabase::create();
    flat->setIndex("Flat");
    views.addTo(*flat);
    flat->train();
    return flat;
}

// "Flat" is exact: the matches of a brute-force L2 matcher, for the same ratio test.
TEST(Recog3D_ViewDatabaseIndex, flat_gives_the_matches_of_brute_force)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views;
    Ptr<ViewDatabase> brute = ViewDatabase::create(Ptr<Feature2D>(), BFMatcher::create(NORM_L2), 0.9);
    Ptr<ViewDatabase> flat = ViewDatabase::create(Ptr<Feature2D>(), Ptr<DescriptorMatcher>(), 0.9);
    flat->setIndex("Flat");
    EXPECT_EQ("Flat", flat->getIndex());
    views.addTo(*brute);
    views.addTo(*flat);
    brute->train();
    flat->train();
    const std::vector<DMatch> expected = matchesOf(*brute, views.query);
    ASSERT_GT(expected.size(), 250u);
    expectSameMatches(expected, matchesOf(*flat, views.query), 1e-2f, "Flat");
    // The index holds the descriptors: the views' copies are released and read back from it.
    for (int v = 0; v < 5; v++)
        EXPECT_EQ(0., cv::norm(views.descriptors[v], flat->getViewDescriptors(v), NORM_INF)) << "view " << v;
}

// A graph index is approximate: on this easy set it finds nearly every exact match.
TEST(Recog3D_ViewDatabaseIndex, hnsw_finds_nearly_the_exact_matches)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views;
    Ptr<ViewDatabase> flat = ViewDatabase::create(), hnsw = ViewDatabase::create();
    flat->setIndex("Flat");
    hnsw->setIndex("HNSW32");
    hnsw->setIndexParameters("efSearch=64");
    views.addTo(*flat);
    views.addTo(*hnsw);
    flat->train();
    hnsw->train();
    const std::vector<DMatch> exact = matchesOf(*flat, views.query), approx = matchesOf(*hnsw, views.query);
    ASSERT_GT(exact.size(), 250u);
    size_t same = 0;
    for (const DMatch& a : approx)
        for (const DMatch& e : exact)
            same += a.queryIdx == e.queryIdx && a.trainIdx == e.trainIdx && a.imgIdx == e.imgIdx;
    EXPECT_GE(same, exact.size() * 95 / 100);
    EXPECT_LE(approx.size(), exact.size() + exact.size() / 20);
}

// addView() after train() grows a FAISS index in place; the default kd-tree is rebuilt.
TEST(Recog3D_ViewDatabaseIndex, adding_a_view_grows_the_index_without_train)
{
    const RandomViews views;
    Ptr<ViewDatabase> kd = ViewDatabase::create();
    views.addTo(*kd, 0, 4);
    kd->train();
    views.addTo(*kd, 4, 5);
    EXPECT_FALSE(kd->isTrained());
    std::vector<DMatch> none;
    EXPECT_THROW(kd->match(views.query, none), cv::Exception);
    if (!haveFaissEngine())
        return;
    Ptr<ViewDatabase> grown = ViewDatabase::create(), whole = ViewDatabase::create();
    grown->setIndex("Flat");
    whole->setIndex("Flat");
    views.addTo(*grown, 0, 4);
    grown->train();
    views.addTo(*grown, 4, 5);
    EXPECT_TRUE(grown->isTrained());
    views.addTo(*whole);
    whole->train();
    const std::vector<DMatch> expected = matchesOf(*whole, views.query);
    size_t fromLast = 0;
    for (const DMatch& m : expected)
        fromLast += m.imgIdx == 4;
    EXPECT_GT(fromLast, 40u);
    expectSameMatches(expected, matchesOf(*grown, views.query), 1e-2f, "grown");
}

// An inverted file searched in all its lists is exact, whether train() built it from every view
// at once or it grew one view at a time; adds that double it trim its lists' spare capacity, and
// its stored rows still read back as added.
TEST(Recog3D_ViewDatabaseIndex, inverted_file_in_all_lists_gives_the_exact_matches_built_or_grown)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views;
    Ptr<ViewDatabase> flat = ViewDatabase::create(), built = ViewDatabase::create(), grown = ViewDatabase::create();
    flat->setIndex("Flat");
    for (const Ptr<ViewDatabase>& db : { built, grown })
    {
        db->setIndex("IVF16,Flat");
        db->setIndexParameters("nprobe=16");
    }
    views.addTo(*flat);
    views.addTo(*built);
    flat->train();
    built->train();
    views.addTo(*grown, 0, 1);
    grown->train();
    for (int v = 1; v < 5; v++)  // 190 rows onto 150 double the index; the later views do not
    {
        views.addTo(*grown, v, v + 1);
        ASSERT_TRUE(grown->isTrained());
    }
    const std::vector<DMatch> expected = matchesOf(*flat, views.query);
    ASSERT_GT(expected.size(), 250u);
    expectSameMatches(expected, matchesOf(*built, views.query), 1e-2f, "built");
    expectSameMatches(expected, matchesOf(*grown, views.query), 1e-2f, "grown");
    for (int v = 0; v < 5; v++)
        EXPECT_EQ(0., cv::norm(views.descriptors[v], grown->getViewDescriptors(v), NORM_INF)) << "view " << v;
}

// "IVF" without a list count takes one from the database's size at train(): the power of two
// nearest 4 sqrt(N), at most N / 39. It is read back from the stored index; a count given stays.
TEST(Recog3D_ViewDatabaseIndex, inverted_file_without_a_count_takes_one_from_the_database_size)
{
    if (!haveFaissEngine())
        return;
    const RandomViews five, thirty(30);  // 1150 descriptors (4 sqrt(N) = 136), 21900 (592)
    Ptr<ViewDatabase> small = ViewDatabase::create(), large = ViewDatabase::create(), kept = ViewDatabase::create();
    small->setIndex("IVF_HNSW8,Flat");
    small->setIndexParameters("nprobe=16");
    large->setIndex("IVF,Flat");
    kept->setIndex("IVF8,Flat");
    five.addTo(*small);
    thirty.addTo(*large);
    five.addTo(*kept);
    EXPECT_EQ("", small->getBuiltIndex());
    for (const Ptr<ViewDatabase>& db : { small, large, kept })
        db->train();
    EXPECT_EQ("IVF16_HNSW8,Flat", small->getBuiltIndex());  // 1150 / 39 = 29 lists at most
    EXPECT_EQ("IVF512,Flat", large->getBuiltIndex());
    EXPECT_EQ("IVF8,Flat", kept->getBuiltIndex());
    EXPECT_EQ("IVF_HNSW8,Flat", small->getIndex());

    Ptr<ViewDatabase> flat = ViewDatabase::create();
    flat->setIndex("Flat");
    five.addTo(*flat);
    flat->train();
    expectSameMatches(matchesOf(*flat, five.query), matchesOf(*small, five.query), 1e-2f, "every list probed");
    Ptr<ViewDatabase> back = readYaml(yamlOf(small), ViewDatabase::create());
    EXPECT_EQ("IVF_HNSW8,Flat", back->getIndex());
    EXPECT_EQ("IVF16_HNSW8,Flat", back->getBuiltIndex());
    back->setIndex("");
    back->train();
    EXPECT_EQ("", back->getBuiltIndex());  // the kd-tree
}

// A removed view stops matching at once, stays removed through save() and read(), and
// train() leaves it out; for the default kd-tree and for FAISS.
TEST(Recog3D_ViewDatabaseIndex, removed_views_stop_matching)
{
    const RandomViews views;
    const bool faiss = haveFaissEngine();
    for (const char* engine : { "", "Flat" })
    {
        if (*engine && !faiss)
            continue;
        Ptr<ViewDatabase> db = ViewDatabase::create();
        db->setIndex(engine);
        views.addTo(*db);
        db->train();
        size_t before = 0;
        for (const DMatch& m : matchesOf(*db, views.query))
            before += m.imgIdx == 1;
        EXPECT_GT(before, 40u) << engine;
        db->removeView(1);
        EXPECT_EQ(2, db->removeLabel("B"));
        EXPECT_EQ(0, db->removeLabel("B"));
        EXPECT_EQ(0, db->removeLabel("no such label"));
        EXPECT_TRUE(db->isTrained()) << engine;
        EXPECT_TRUE(db->isViewRemoved(1) && db->isViewRemoved(3) && db->isViewRemoved(4) && !db->isViewRemoved(0));
        EXPECT_TRUE(db->getViewDescriptors(1).empty());
        EXPECT_THROW(db->removeView(5), cv::Exception);
        EXPECT_THROW(db->isViewRemoved(-1), cv::Exception);
        const std::vector<DMatch> left = matchesOf(*db, views.query);
        EXPECT_GT(left.size(), 50u) << engine;
        for (const DMatch& m : left)
            ASSERT_TRUE(m.imgIdx == 0 || m.imgIdx == 2) << engine;
        Ptr<ViewDatabase> back = readYaml(yamlOf(db), ViewDatabase::create());
        if (!back->isTrained())
            back->train();
        expectSameMatches(left, matchesOf(*back, views.query), 1e-2f, engine);
        db->train();
        expectSameMatches(left, matchesOf(*db, views.query), 1e-2f, engine);
        EXPECT_EQ(5, db->getNumViews());
    }
}

// A saved FAISS index is read as it was stored: trained, the same matches, without train().
// One that does not match its checksum or its views is refused, and the database kept.
TEST(Recog3D_ViewDatabaseIndex, stored_index_is_read_back_and_checked)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views;
    Ptr<ViewDatabase> db = ViewDatabase::create();
    db->setIndex("HNSW16");
    db->setIndexParameters("efSearch=32");
    views.addTo(*db);
    db->train();
    const std::vector<DMatch> expected = matchesOf(*db, views.query);
    // The graph's distances are OpenCV's (hal::normL2Sqr_), not FAISS's scalar ones.
    for (const DMatch& m : expected)
        ASSERT_EQ(std::sqrt(hal::normL2Sqr_(views.query.ptr<float>(m.queryIdx),
                                            views.descriptors[m.imgIdx].ptr<float>(m.trainIdx), 128)),
                  m.distance);
    const std::string text = yamlOf(db);
    EXPECT_NE(std::string::npos, text.find("indexData"));
    Ptr<ViewDatabase> back = readYaml(text, ViewDatabase::create());
    EXPECT_TRUE(back->isTrained());
    EXPECT_EQ("HNSW16", back->getIndex());
    EXPECT_EQ("efSearch=32", back->getIndexParameters());
    expectSameMatches(expected, matchesOf(*back, views.query), 0.f, "read back");
    for (int v = 0; v < 5; v++)
        EXPECT_EQ(0., cv::norm(views.descriptors[v], back->getViewDescriptors(v), NORM_INF)) << "view " << v;

    // A view's keypoint count that disagrees with the index, and a damaged checksum.
    std::string fewer = text;
    const size_t count = fewer.find("count: 150");
    ASSERT_NE(std::string::npos, count);
    fewer.replace(count, 10, "count: 149");
    std::string damaged = text;
    const size_t sum = damaged.find("checksum: ");
    ASSERT_NE(std::string::npos, sum);
    damaged[sum + 12] = damaged[sum + 12] == '0' ? '1' : '0';
    for (const std::string& bad : { fewer, damaged })
    {
        Ptr<ViewDatabase> kept = ViewDatabase::create();
        views.addTo(*kept, 0, 1);
        EXPECT_THROW(readYaml(bad, kept), cv::Exception);
        EXPECT_EQ(1, kept->getNumViews());
        EXPECT_EQ("", kept->getIndex());
    }
}

// An index trained apart from the views (trainIndex()) on a generic sample: train() adds the
// views to it without training, a database trained on no views grows in place, and the training
// survives train(), clear() and a model's round trip until it is dropped.
TEST(Recog3D_ViewDatabaseIndex, index_trained_apart_is_kept_and_only_added_to)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views;
    const Mat sample = genericSample();
    Ptr<ViewDatabase> flat = exactDatabaseOf(views), db = ViewDatabase::create();
    const std::vector<DMatch> expected = matchesOf(*flat, views.query);
    EXPECT_THROW(db->trainIndex(sample), cv::Exception);  // the kd-tree is not trained apart
    db->setIndex("IVF,Flat");
    db->setIndexParameters("nprobe=64");  // every list: exact
    db->trainIndex(sample);
    EXPECT_TRUE(db->isIndexTrainedApart());
    // Views of 1150 descriptors would train 16 lists; the sample of 4000 trained 64.
    db->train();
    EXPECT_EQ("IVF64,Flat", db->getBuiltIndex());
    EXPECT_TRUE(matchesOf(*db, views.query).empty());
    views.addTo(*db);
    EXPECT_TRUE(db->isTrained());  // each view joined the lists in place
    expectSameMatches(expected, matchesOf(*db, views.query), 1e-2f, "grown");
    db->removeView(4);
    db->train();
    EXPECT_EQ("IVF64,Flat", db->getBuiltIndex());
    Ptr<ViewDatabase> back = readYaml(yamlOf(db), ViewDatabase::create());
    EXPECT_TRUE(back->isIndexTrainedApart());
    back->clear();
    views.addTo(*back);
    back->train();
    EXPECT_EQ("IVF64,Flat", back->getBuiltIndex());
    expectSameMatches(expected, matchesOf(*back, views.query), 1e-2f, "read back, cleared, trained");
    back->setIndex("IVF,Flat");  // the same engine keeps it
    EXPECT_TRUE(back->isIndexTrainedApart());
    back->trainIndex(Mat());
    EXPECT_FALSE(back->isIndexTrainedApart());
    back->train();
    EXPECT_EQ("IVF16,Flat", back->getBuiltIndex());
    db->setIndex("HNSW16");
    EXPECT_FALSE(db->isIndexTrainedApart());

    // With distinctiveness on, a view added after train() waits for the train() that computes the
    // training-side distances, even where train() saw a single label (and so computed none).
    Ptr<ViewDatabase> distinct = ViewDatabase::create();
    distinct->setIndex("IVF,Flat");
    distinct->setDistinctiveness(0.8);
    distinct->trainIndex(sample);
    distinct->train();
    views.addTo(*distinct, 0, 1);
    EXPECT_FALSE(distinct->isTrained());
    distinct->train();
    views.addTo(*distinct, 1, 5);
    EXPECT_FALSE(distinct->isTrained());
    distinct->train();
    EXPECT_EQ("IVF64,Flat", distinct->getBuiltIndex());

    // Refused, and the training kept: another width, NaN, a sample too small for its lists.
    back->setIndex("IVF256,Flat");
    back->trainIndex(sample);
    Mat narrow(4000, 64, CV_32F, Scalar(1)), nan = sample.clone();
    nan.at<float>(5, 5) = std::numeric_limits<float>::quiet_NaN();
    back->setIndex("IVF256,Flat");
    for (const Mat& bad : { narrow, nan })
        EXPECT_THROW(back->trainIndex(bad), cv::Exception);
    EXPECT_TRUE(back->isIndexTrainedApart());
    back->setIndex("IVF4096,Flat");
    EXPECT_THROW(back->trainIndex(sample), cv::Exception);
    back->setIndex("IVF256,Flat");
    back->trainIndex(sample);
    back->train();
    EXPECT_EQ("IVF256,Flat", back->getBuiltIndex());

    // A model whose trained index is damaged, or claims another width, is refused.
    const std::string text = yamlOf(back);
    const size_t node = text.find("indexTraining:");
    ASSERT_NE(std::string::npos, node);
    std::string damaged = text, wider = text;
    const size_t sum = damaged.find("checksum: ", node);
    damaged[sum + 12] = damaged[sum + 12] == '0' ? '1' : '0';
    const size_t cols = wider.find("cols: 128", node);
    ASSERT_NE(std::string::npos, cols);
    wider.replace(cols, 9, "cols: 129");
    for (const std::string& bad : { damaged, wider })
    {
        Ptr<ViewDatabase> kept = ViewDatabase::create();
        EXPECT_THROW(readYaml(bad, kept), cv::Exception);
        EXPECT_FALSE(kept->isIndexTrainedApart());
    }
}

// Binary descriptors: "BFlat" is exact Hamming search, the default brute force's matches.
//! The views whose rows the FAISS index of `db`'s model holds.
std::vector<int> viewsInIndex(const Ptr<ViewDatabase>& db)
{
    FileStorage fs(yamlOf(db), FileStorage::READ | FileStorage::MEMORY);
    std::vector<int> views;
    fs["indexData"]["views"] >> views;
    return views;
}

// train() of an index trained apart adds the views that wait to it as it is, and keeps the rows
// of a removed view while they are at most 5% of its rows; more removed, or its parameters
// changed, build it again. Either way the matches are the exact ones of the views there are, and
// the model reads back to the same matches.
TEST(Recog3D_ViewDatabaseIndex, train_of_an_index_trained_apart_adds_the_views_that_wait)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views(20);  // 10,600 rows
    const Mat sample = genericSample();
    Ptr<ViewDatabase> flat = exactDatabaseOf(views), db = ViewDatabase::create();
    db->setIndex("IVF,Flat");
    db->setIndexParameters("nprobe=64");  // every list: exact
    db->trainIndex(sample);
    db->train();
    views.addTo(*db, 0, 2);  // in place
    ASSERT_TRUE(db->isTrained());
    db->setDistinctiveness(0.8);  // the next views wait for train()
    views.addTo(*db, 2);
    ASSERT_FALSE(db->isTrained());
    db->setDistinctiveness(0);
    db->train();
    ASSERT_TRUE(db->isTrained());
    expectSameMatches(matchesOf(*flat, views.query), matchesOf(*db, views.query), 1e-2f, "views that waited");
    for (int v = 0; v < 20; v++)
        EXPECT_EQ(0., cv::norm(views.descriptors[v], db->getViewDescriptors(v), NORM_INF)) << "view " << v;
    Ptr<ViewDatabase> back = readYaml(yamlOf(db), ViewDatabase::create());
    back->train();
    expectSameMatches(matchesOf(*flat, views.query), matchesOf(*back, views.query), 1e-2f, "read back, trained");

    std::vector<int> all, kept;
    for (int v = 0; v < 20; v++)
    {
        all.push_back(v);
        if (v != 1 && v != 19)
            kept.push_back(v);
    }
    //! Removes `view` from both databases and trains them: the same matches, `indexed` in the index.
    const auto removeAndTrain = [&](int view, const std::vector<int>& indexed, const char* what) {
        for (const Ptr<ViewDatabase>& d : { flat, db })
        {
            d->removeView(view);
            d->train();
        }
        EXPECT_EQ(indexed, viewsInIndex(db)) << what;
        expectSameMatches(matchesOf(*flat, views.query), matchesOf(*db, views.query), 1e-2f, what);
    };
    // View 1 holds 190 of the rows, 1.8%: they stay, skipped.
    removeAndTrain(1, all, "a view removed");
    EXPECT_TRUE(db->getViewDescriptors(1).empty());
    back = readYaml(yamlOf(db), ViewDatabase::create());
    ASSERT_TRUE(back->isTrained());
    expectSameMatches(matchesOf(*flat, views.query), matchesOf(*back, views.query), 1e-2f, "removed, read back");
    // With view 19's 910 rows as well, 10.4% are removed: the index is built anew without them.
    removeAndTrain(19, kept, "two views removed");
    for (int v : kept)
        EXPECT_EQ(0., cv::norm(views.descriptors[v], db->getViewDescriptors(v), NORM_INF)) << "view " << v;
    db->setIndexParameters("nprobe=1");
    db->train();
    std::vector<DMatch> exact = matchesOf(*flat, views.query), oneList = matchesOf(*db, views.query);
    EXPECT_FALSE(exact.size() == oneList.size() &&
                 std::equal(exact.begin(), exact.end(), oneList.begin(), [](const DMatch& a, const DMatch& b) {
                     return a.queryIdx == b.queryIdx && a.trainIdx == b.trainIdx && a.imgIdx == b.imgIdx;
                 }))
        << "nprobe=1 searches one list of 64, and gives other matches than the exact ones";
}

TEST(Recog3D_ViewDatabaseIndex, binary_flat_gives_the_matches_of_brute_force)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    if (!haveFaissEngine())
        return;
    const Mat box = imread(boxPath, IMREAD_GRAYSCALE), scene = imread(scenePath, IMREAD_GRAYSCALE);
    Ptr<ViewDatabase> brute = ViewDatabase::create(ORB::create(1500)), flat = ViewDatabase::create(ORB::create(1500));
    flat->setIndex("BFlat");
    for (Ptr<ViewDatabase> db : { brute, flat })
    {
        db->addView(box, "box");
        db->addView(scene(Rect(0, 0, 300, 200)), "corner");
        db->train();
    }
    std::vector<KeyPoint> kps;
    Mat desc;
    brute->detectAndCompute(scene, kps, desc);
    const std::vector<DMatch> expected = matchesOf(*brute, desc), got = matchesOf(*flat, desc);
    ASSERT_GT(expected.size(), 100u);
    // Equal Hamming distances may be ordered differently: compare the distances and views.
    ASSERT_EQ(expected.size(), got.size());
    for (size_t i = 0; i < expected.size(); i++)
    {
        EXPECT_EQ(expected[i].queryIdx, got[i].queryIdx);
        EXPECT_EQ(expected[i].distance, got[i].distance);
    }
    for (int v = 0; v < 2; v++)  // read back from the index, which holds them
        EXPECT_EQ(0., cv::norm(brute->getViewDescriptors(v), flat->getViewDescriptors(v), NORM_HAMMING)) << v;
    Ptr<ViewDatabase> back = readYaml(yamlOf(flat), ViewDatabase::create(ORB::create(1500)));
    EXPECT_TRUE(back->isTrained());
    EXPECT_EQ(got.size(), matchesOf(*back, desc).size());
    back->train();  // from the descriptors read back
    EXPECT_EQ(got.size(), matchesOf(*back, desc).size());

    // A binary inverted file without a list count takes one too: N / 39 rounded down to a power of two here.
    back->setIndex("BIVF");
    back->train();
    const int rows = (int)(back->getViewKeypoints(0).size() + back->getViewKeypoints(1).size());
    int lists = 1;
    while (lists * 2 * 39 <= rows)
        lists *= 2;
    ASSERT_LT(lists * 2, 4 * std::sqrt((double)rows));  // so N / 39, not 4 sqrt(N), decides
    EXPECT_EQ("BIVF" + std::to_string(lists), back->getBuiltIndex());
    EXPECT_FALSE(matchesOf(*back, desc).empty());
}

// Engines and parameters FAISS refuses throw cv::Exception at train(), not at setIndex().
TEST(Recog3D_ViewDatabaseIndex, refused_engines_throw)
{
    if (!haveFaissEngine())
        return;
    const RandomViews views;
    const char* bad[][2] = { { "NoSuchIndex", "" }, { "HNSW32", "noSuchParameter=3" }, { "BFlat", "" },
                             { "IVF4096,Flat", "" } };
    for (const auto& engine : bad)
    {
        Ptr<ViewDatabase> db = ViewDatabase::create();
        db->setIndex(engine[0]);
        db->setIndexParameters(engine[1]);
        views.addTo(*db);
        EXPECT_THROW(db->train(), cv::Exception) << engine[0] << " " << engine[1];
        EXPECT_FALSE(db->isTrained());
        db->setIndex("");
        db->setIndexParameters("");
        db->train();
        EXPECT_FALSE(matchesOf(*db, views.query).empty());
    }
}

}} // namespace
