// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer: queries from several threads, with every matcher kind.
#include "test_precomp.hpp"
#include "test_recognizer_scenes.hpp"

#include <atomic>
#include <chrono>
#include <memory>
#include <thread>

namespace opencv_test { namespace {

using namespace recog3d_test;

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

// The thread-safety promise holds for every matcher path: the binary default (ORB), a
// user's FlannBasedMatcher and BFMatcher, a matcher class of the user's own, which is
// called under a lock, and FAISS indexes (float and binary) in a build with FAISS.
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
        const char* index;
    } kinds[] = {
        { "ORB, default binary matcher", ORB::create(1500), Ptr<DescriptorMatcher>(), "" },
        { "SIFT, FlannBasedMatcher", SIFT::create(), FlannBasedMatcher::create(), "" },
        { "SIFT, BFMatcher", SIFT::create(), BFMatcher::create(NORM_L2), "" },
        { "SIFT, a matcher class of the user's", SIFT::create(), makePtr<OverlapCountingMatcher>(active, overlaps),
          "" },
        { "SIFT, FAISS HNSW32", SIFT::create(), Ptr<DescriptorMatcher>(), "HNSW32" },
        { "ORB, FAISS BFlat", ORB::create(1500), Ptr<DescriptorMatcher>(), "BFlat" },
    };
    for (const auto& kind : kinds)
    {
        SCOPED_TRACE(kind.what);
        Ptr<HoughRecognizer> rec = HoughRecognizer::create(kind.features, kind.matcher);
        if (!setFaissIndex(*rec->getDatabase(), kind.index))  // a build without FAISS
            continue;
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

/** Views are added and removed while 3 other threads query `rec` (on a FAISS index): each query
sees the database before or after each change, never in between, so every query finds the
object trained first, and only the objects that exist. The query threads run on until the
writer's rounds are over; after each change the writer waits for one more query (10 s at most),
so that the changes and the queries interleave. With `trainAfterRemoval`, each removal is
followed by train(). */
void addAndRemoveWhileQuerying(const Ptr<HoughRecognizer>& rec, bool trainAfterRemoval)
{
    const Mat first = noiseImage(Size(240, 180), 71), second = noiseImage(Size(200, 200), 72);
    Mat query = texturedImage(Size(800, 600), 73);
    pasteWarped(query, first, Matx33d(0.9, 0.1, 40, -0.05, 0.95, 100, 3e-4, 1e-4, 1));
    pasteWarped(query, second, Matx33d(1.0, -0.1, 450, 0.1, 0.9, 250, -2e-4, 3e-4, 1));
    rec->addView(first, "first");
    rec->train();
    std::vector<KeyPoint> secondKps, queryKps;
    Mat secondDesc, queryDesc;
    rec->getDatabase()->detectAndCompute(second, secondKps, secondDesc);
    rec->getDatabase()->detectAndCompute(query, queryKps, queryDesc);

    std::atomic<bool> done(false);
    std::atomic<int> queries(0), withoutFirst(0), unknownLabel(0), withSecond(0), failed(0);
    std::vector<std::thread> readers;
    for (int t = 0; t < 3; t++)
        readers.emplace_back([&] {
            while (!done)
            {
                try
                {
                    std::vector<Detection> dets;
                    rec->recognizeFeatures(queryKps, queryDesc, query.size(), dets);
                    bool hasFirst = false;
                    for (const Detection& d : dets)
                    {
                        hasFirst = hasFirst || d.label == "first";
                        withSecond += d.label == "second";
                        unknownLabel += d.label != "first" && d.label != "second";
                    }
                    withoutFirst += !hasFirst;
                }
                catch (const cv::Exception&)
                {
                    failed++;
                }
                queries++;
            }
        });
    const auto oneMoreQuery = [&] {
        const int before = queries;
        const auto until = std::chrono::steady_clock::now() + std::chrono::seconds(10);
        while (queries <= before && std::chrono::steady_clock::now() < until)
            std::this_thread::sleep_for(std::chrono::milliseconds(1));
    };
    for (int round = 0; round < 4; round++)
    {
        rec->addViewFeatures(secondKps, secondDesc, "second", second.size());
        oneMoreQuery();
        EXPECT_EQ(1, rec->getDatabase()->removeLabel("second"));
        if (trainAfterRemoval)
            rec->train();
        oneMoreQuery();
    }
    done = true;
    for (std::thread& t : readers)
        t.join();
    EXPECT_TRUE(rec->getDatabase()->isTrained());
    EXPECT_EQ(0, failed.load());
    EXPECT_EQ(0, withoutFirst.load());
    EXPECT_EQ(0, unknownLabel.load());
    EXPECT_GT(withSecond.load(), 0) << queries.load() << " queries";
    std::vector<Detection> dets;
    rec->recognizeFeatures(queryKps, queryDesc, query.size(), dets);
    ASSERT_EQ(1u, dets.size());
    EXPECT_EQ("first", dets[0].label);
}

TEST(Recog3D_HoughRecognizer, concurrent_adds_and_removals_while_querying)
{
    const TestThreads threadsForTheTest;
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    if (setFaissIndex(*rec->getDatabase(), "Flat"))
        addAndRemoveWhileQuerying(rec, false);
}

// An index trained apart keeps a removed view's rows up to 5% of its rows; the second object is
// about half of them, so each train() after its removal builds a new copy of the index, under a
// shared lock while the queries go on, and takes it under the lock alone.
TEST(Recog3D_HoughRecognizer, concurrent_rebuilds_of_an_index_trained_apart_while_querying)
{
    const TestThreads threadsForTheTest;
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    if (!setFaissIndex(*rec->getDatabase(), "IVF,Flat"))
        return;
    rec->getDatabase()->setIndexParameters("nprobe=64");  // every list: exact
    Mat sample(4000, 128, CV_32F);
    RNG(7).fill(sample, RNG::UNIFORM, 0, 60);
    rec->getDatabase()->trainIndex(sample);
    addAndRemoveWhileQuerying(rec, true);
    EXPECT_EQ("IVF64,Flat", rec->getDatabase()->getBuiltIndex());
    FileStorage model(yamlOf(rec->getDatabase()), FileStorage::READ | FileStorage::MEMORY);
    std::vector<int> indexed;
    model["indexData"]["views"] >> indexed;
    EXPECT_EQ(std::vector<int>({ 0 }), indexed) << "the removed views' rows are gone from the index";
}

}} // namespace
