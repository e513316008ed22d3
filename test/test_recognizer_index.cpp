// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer over a FAISS index: the detections of exact search and views added after
// train() (skipped, after checking the refusal, in a build without FAISS); and models that keep
// their views and index in a data file beside them.
#include "test_precomp.hpp"
#include "test_recognizer_scenes.hpp"

#include <opencv2/core/utils/filesystem.hpp>

namespace opencv_test { namespace {

using namespace recog3d_test;

//! Two noise objects pasted with perspective warps into clutter, and a distractor view.
struct TwoObjects
{
    Mat objects[2] = { noiseImage(Size(240, 180), 61), noiseImage(Size(200, 200), 62) };
    Mat distractor = noiseImage(Size(240, 180), 63);
    Mat query = texturedImage(Size(800, 600), 64);
    TwoObjects()
    {
        pasteWarped(query, objects[0], Matx33d(0.9, 0.1, 40, -0.05, 0.95, 100, 3e-4, 1e-4, 1));
        pasteWarped(query, objects[1], Matx33d(1.0, -0.1, 450, 0.1, 0.9, 250, -2e-4, 3e-4, 1));
    }
};

/** A recognizer with the given matcher and index engine, trained on the first object and the
distractor; the second object is added after train() when `addLater`, else before it. */
Ptr<HoughRecognizer> twoObjectRecognizer(const TwoObjects& scene, const Ptr<DescriptorMatcher>& matcher,
                                         const String& index, bool addLater = false)
{
    Ptr<HoughRecognizer> rec = HoughRecognizer::create(Ptr<Feature2D>(), matcher);
    rec->getDatabase()->setIndex(index);
    rec->addView(scene.objects[0], "first");
    rec->addView(scene.distractor, "distractor");
    if (!addLater)
        rec->addView(scene.objects[1], "second");
    rec->train();
    if (addLater)
        rec->addView(scene.objects[1], "second");
    return rec;
}

std::vector<String> labelsOf(std::vector<Detection> dets)
{
    std::sort(dets.begin(), dets.end(), [](const Detection& a, const Detection& b) { return a.view < b.view; });
    std::vector<String> labels;
    for (const Detection& d : dets)
        labels.push_back(d.label);
    return labels;
}

bool faissRefusedUnlessBuilt()
{
    return setFaissIndex(*ViewDatabase::create(), "Flat");
}

// FAISS's exact index gives the detections of brute-force search; a graph index the labels.
TEST(Recog3D_HoughRecognizer, faiss_index_gives_the_detections_of_exact_search)
{
    if (!faissRefusedUnlessBuilt())
        return;
    const TwoObjects scene;
    std::vector<Detection> exact, flat, hnsw, grown;
    twoObjectRecognizer(scene, BFMatcher::create(NORM_L2), "")->recognize(scene.query, exact);
    twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "Flat")->recognize(scene.query, flat);
    twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "HNSW32")->recognize(scene.query, hnsw);
    ASSERT_EQ((std::vector<String>{ "first", "second" }), labelsOf(exact));
    expectSameDetections(exact, flat, "Flat");
    EXPECT_EQ(labelsOf(exact), labelsOf(hnsw));
    // The second object added after train(): searchable at once, without a rebuild.
    Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "Flat", true);
    EXPECT_TRUE(rec->getDatabase()->isTrained());
    rec->recognize(scene.query, grown);
    EXPECT_EQ(labelsOf(exact), labelsOf(grown));
    // Removed: the second object is no longer found, at once.
    EXPECT_EQ(1, rec->getDatabase()->removeLabel("second"));
    rec->recognize(scene.query, grown);
    EXPECT_EQ((std::vector<String>{ "first" }), labelsOf(grown));
}

//! The bytes of the file `path` (a model's text, or its data file).
std::string fileText(const std::string& path)
{
    std::ifstream in(path, std::ios::binary);
    return std::string((std::istreambuf_iterator<char>(in)), std::istreambuf_iterator<char>());
}

//! Swaps the values (up to the line's end) of the first two lines with `key`; false if there are fewer.
bool swapFirstTwoValues(std::string& text, const std::string& key)
{
    const size_t a = text.find(key), b = a == std::string::npos ? a : text.find(key, a + 1);
    if (b == std::string::npos)
        return false;
    const size_t aFrom = a + key.size(), aTo = text.find('\n', aFrom);
    const size_t bFrom = b + key.size(), bTo = text.find('\n', bFrom);
    const std::string va = text.substr(aFrom, aTo - aFrom), vb = text.substr(bFrom, bTo - bFrom);
    text.replace(bFrom, bTo - bFrom, va);
    text.replace(aFrom, aTo - aFrom, vb);
    return true;
}

//! Changes one byte in the middle of `path`, or cuts the file at its middle.
void damageFile(const String& path, bool cut)
{
    std::string bytes = fileText(path);
    if (cut)
        bytes.resize(bytes.size() / 2);
    else
        bytes[bytes.size() / 2] ^= 0x5a;
    std::ofstream(path, std::ios::binary | std::ios::trunc) << bytes;
}

// An index trained apart from the views goes with the saved model, in its data file: views added
// to an empty trained index give the exact index's detections, and after load() train() adds to
// it again without training. A model that states another size for it is refused.
TEST(Recog3D_HoughRecognizer, index_trained_apart_goes_with_the_saved_model)
{
    if (!faissRefusedUnlessBuilt())
        return;
    const TwoObjects scene;
    std::vector<Detection> flat, got;
    twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "Flat")->recognize(scene.query, flat);
    ASSERT_EQ(2u, flat.size());
    Mat sample(2000, 128, CV_32F);
    RNG(3).fill(sample, RNG::UNIFORM, 0, 100);
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->getDatabase()->setIndex("IVF16,Flat");
    rec->getDatabase()->setIndexParameters("nprobe=16");  // every list: exact
    rec->getDatabase()->trainIndex(sample);
    rec->train();
    rec->addView(scene.objects[0], "first");
    rec->addView(scene.distractor, "distractor");
    rec->addView(scene.objects[1], "second");
    ASSERT_TRUE(rec->getDatabase()->isTrained());
    rec->recognize(scene.query, got);
    expectSameDetections(flat, got, "grown from no views");
    const std::string path = cv::tempfile(".yml");
    rec->save(path);
    Ptr<HoughRecognizer> back = HoughRecognizer::load(path);
    EXPECT_TRUE(back->getDatabase()->isIndexTrainedApart());
    back->recognize(scene.query, got);
    expectSameDetections(flat, got, "loaded");
    back->train();  // a rebuild, from the views' descriptors as the index stores them
    EXPECT_EQ("IVF16,Flat", back->getDatabase()->getBuiltIndex());
    back->recognize(scene.query, got);
    expectSameDetections(flat, got, "loaded, trained again");
    std::string text = fileText(path);
    const size_t size = text.find("size: ", text.find("indexTraining:"));
    ASSERT_NE(std::string::npos, size);
    text.insert(size + 6, "1");
    std::ofstream(path, std::ios::trunc) << text;
    EXPECT_THROW(HoughRecognizer::load(path), cv::Exception);
    removeModel(path);
}

// save() puts the views' keypoints and descriptors, and a FAISS index, in a data file beside
// the model, in every format, for the kd-tree and FAISS alike; load() reads them back with the
// same detections, a FAISS index already trained. Saving again replaces that file; a damaged,
// cut or missing one is refused.
TEST(Recog3D_HoughRecognizer, model_keeps_its_views_and_index_beside_it)
{
    const TwoObjects scene;
    std::vector<String> engines = { "" };
    if (faissRefusedUnlessBuilt())
        engines.push_back("HNSW16");
    for (const String& engine : engines)
    {
        Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), engine, !engine.empty());
        std::vector<Detection> expected, got;
        rec->recognize(scene.query, expected);
        ASSERT_EQ(2u, expected.size()) << engine;
        for (const char* ext : { ".yml", ".xml.gz", ".json" })
        {
            const std::string path = cv::tempfile(ext), what = engine + ext;
            rec->save(path);
            const std::vector<String> first = dataFilesOf(path);
            ASSERT_EQ(1u, first.size()) << what;
            Ptr<HoughRecognizer> back = HoughRecognizer::load(path);
            EXPECT_EQ(engine, back->getDatabase()->getIndex()) << what;
            EXPECT_TRUE(back->getDatabase()->isTrained()) << what;
            for (int v = 0; v < 3; v++)
            {
                const Ptr<ViewDatabase> a = rec->getDatabase(), b = back->getDatabase();
                const std::vector<KeyPoint> ka = a->getViewKeypoints(v), kb = b->getViewKeypoints(v);
                ASSERT_EQ(ka.size(), kb.size()) << what;
                for (size_t i = 0; i < ka.size(); i++)
                    ASSERT_TRUE(ka[i].pt == kb[i].pt && ka[i].size == kb[i].size && ka[i].angle == kb[i].angle &&
                                ka[i].octave == kb[i].octave) << what;
                EXPECT_EQ(0, cv::norm(a->getViewDescriptors(v), b->getViewDescriptors(v), NORM_INF)) << what;
            }
            back->recognize(scene.query, got);
            expectSameDetections(expected, got, what);
            if (std::string(ext) == ".yml")
            {
                // A model that gives the first view's keypoint count to the second and the second's to
                // the first: the same bytes in all, but the checksum binds each view's counts.
                std::string text = fileText(path);
                ASSERT_TRUE(swapFirstTwoValues(text, "count: ") && swapFirstTwoValues(text, "descriptorRows: "));
                const std::string lying = path + ".lying.yml";
                std::ofstream(lying) << text;
                EXPECT_THROW(HoughRecognizer::load(lying), cv::Exception) << what;
                std::remove(lying.c_str());
            }
            // Saved again: one data file, the new one.
            back->save(path);
            const std::vector<String> second = dataFilesOf(path);
            ASSERT_EQ(1u, second.size()) << what;
            EXPECT_NE(first[0], second[0]) << what;
            HoughRecognizer::load(path)->recognize(scene.query, got);
            expectSameDetections(expected, got, what);
            // One byte changed in the middle of the data file, the file cut, then the file gone.
            damageFile(second[0], false);
            EXPECT_THROW(HoughRecognizer::load(path), cv::Exception) << what;
            back->save(path);
            damageFile(dataFilesOf(path)[0], true);
            EXPECT_THROW(HoughRecognizer::load(path), cv::Exception) << what;
            const String third = dataFilesOf(path)[0];
            std::remove(third.c_str());
            try
            {
                HoughRecognizer::load(path);
                ADD_FAILURE() << what << ": a model without its data file loaded";
            }
            catch (const cv::Exception& e)
            {
                EXPECT_NE(std::string::npos, e.err.find(third.substr(third.find_last_of('/') + 1))) << e.err;
            }
            std::remove(path.c_str());
        }
        // Written into one FileStorage (Algorithm::write()), the model holds its views and index itself.
        HoughRecognizer::loadFromString(modelString(rec))->recognize(scene.query, got);
        expectSameDetections(expected, got, engine + " in memory");
    }
}

//! load() of `path` with its FAISS index mapped.
Ptr<HoughRecognizer> loadMapped(const std::string& path, const Ptr<Feature2D>& features = Ptr<Feature2D>())
{
    return HoughRecognizer::load(path, features, Ptr<DescriptorMatcher>(), "", true);
}

// load() with mapIndex maps an inverted file's lists from the data file: the detections of the
// model read whole; saved again, it writes the bytes it maps; a view added copies the lists into
// memory. A damaged views part is refused, damaged lists give a cv::Exception, a cut file too,
// and a model without the checksum of its views part is read whole. ORB's binary inverted file
// maps too.
TEST(Recog3D_HoughRecognizer, saved_inverted_file_loads_memory_mapped)
{
    if (!faissRefusedUnlessBuilt())
        return;
    const TwoObjects scene;
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->getDatabase()->setIndex("IVF4,Flat");
    rec->getDatabase()->setIndexParameters("nprobe=4");  // every list: exact
    rec->addView(scene.objects[0], "first");
    rec->addView(scene.distractor, "distractor");
    rec->addView(scene.objects[1], "second");
    rec->train();
    std::vector<Detection> expected, got;
    rec->recognize(scene.query, expected);
    ASSERT_EQ(2u, expected.size());
    const std::string path = cv::tempfile(".yml"), again = cv::tempfile(".yml");
    rec->save(path);
    EXPECT_FALSE(HoughRecognizer::load(path)->getDatabase()->isIndexMapped());
    Ptr<HoughRecognizer> mapped = loadMapped(path);
    ASSERT_TRUE(mapped->getDatabase()->isIndexMapped());
    mapped->recognize(scene.query, got);
    expectSameDetections(expected, got, "mapped");
    mapped->save(again);
    Ptr<HoughRecognizer> reread = HoughRecognizer::load(again);
    EXPECT_FALSE(reread->getDatabase()->isIndexMapped());
    reread->recognize(scene.query, got);
    expectSameDetections(expected, got, "saved from the mapping");
    mapped->addView(scene.distractor, "distractor again");
    EXPECT_FALSE(mapped->getDatabase()->isIndexMapped());
    EXPECT_TRUE(mapped->getDatabase()->isTrained());
    mapped->recognize(scene.query, got);
    EXPECT_EQ(labelsOf(expected), labelsOf(got));
    mapped.release();
    // Damage: a byte of the first view's keypoints, then the last bytes of the last list (its ids).
    const String data = dataFilesOf(path)[0];
    const std::string text = fileText(data);
    const auto rewrite = [&](size_t at, size_t n, char c) {
        std::string damaged = text;
        damaged.replace(at, n, std::string(n, c));
        std::ofstream(data, std::ios::binary | std::ios::trunc) << damaged;
    };
    rewrite(100, 1, (char)(text[100] ^ 0x5a));
    EXPECT_THROW(loadMapped(path), cv::Exception);
    rewrite(text.size() - 64, 64, (char)0x7f);
    Ptr<HoughRecognizer> damaged = loadMapped(path);
    EXPECT_THROW(damaged->recognize(scene.query, got), cv::Exception);
    damaged.release();
    std::ofstream(data, std::ios::binary | std::ios::trunc) << text.substr(0, text.size() - 100);
    EXPECT_THROW(loadMapped(path), cv::Exception);
    std::ofstream(data, std::ios::binary | std::ios::trunc) << text;
    // Without the views part's checksum (as a model written before it): read whole.
    std::string model = fileText(path);
    const size_t key = model.find("viewsChecksum:");
    ASSERT_NE(std::string::npos, key);
    const size_t line = model.rfind('\n', key) + 1;
    model.erase(line, model.find('\n', key) + 1 - line);
    std::ofstream(path, std::ios::trunc) << model;
    Ptr<HoughRecognizer> whole = loadMapped(path);
    EXPECT_FALSE(whole->getDatabase()->isIndexMapped());
    whole->recognize(scene.query, got);
    expectSameDetections(expected, got, "read whole");
    // Binary descriptors: FAISS's binary inverted file maps too.
    Ptr<HoughRecognizer> orb = HoughRecognizer::create(ORB::create(1500));
    orb->getDatabase()->setIndex("BIVF4");
    orb->getDatabase()->setIndexParameters("nprobe=4");
    orb->addView(scene.objects[0], "first");
    orb->addView(scene.distractor, "distractor");
    orb->train();
    orb->recognize(scene.query, expected);
    ASSERT_FALSE(expected.empty());
    orb->save(again);
    Ptr<HoughRecognizer> orbMapped = loadMapped(again, ORB::create(1500));
    EXPECT_TRUE(orbMapped->getDatabase()->isIndexMapped());
    orbMapped->recognize(scene.query, got);
    expectSameDetections(expected, got, "binary, mapped");
    removeModel(path);
    removeModel(again);
}

// The kd-tree's trees are saved in the data file when they index exactly the views saved, and
// load() reads them instead of building them; after a view is removed they are not saved, and
// load() builds the trees again. Either way the loaded database matches as the saved one does
// once trained. A keypoint cap lowered after the views were added leaves the saved views whole.
TEST(Recog3D_HoughRecognizer, model_keeps_its_kd_trees_while_they_fit_its_views)
{
    const TwoObjects scene;
    Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "");
    ASSERT_GT(rec->getDatabase()->getViewKeypoints(0).size(), 10u);
    rec->getDatabase()->setMaxKeypoints(10);
    Mat query;
    std::vector<KeyPoint> keypoints;
    SIFT::create()->detectAndCompute(scene.query, noArray(), keypoints, query);
    for (int removed = 0; removed < 2; removed++)
    {
        if (removed)
            rec->getDatabase()->removeView(1);
        const std::string path = cv::tempfile(".yml");
        rec->save(path);
        const std::string text = fileText(path), stored = removed ? "kdTrees: 0" : "kdTrees: 1";
        const size_t at = text.find(stored);
        ASSERT_NE(std::string::npos, at) << stored;
        std::vector<DMatch> expected, got;
        if (removed)  // until train(), the trees hold the removed view's rows
            rec->train();
        rec->getDatabase()->match(query, expected);
        HoughRecognizer::load(path)->getDatabase()->match(query, got);
        ASSERT_EQ(expected.size(), got.size()) << stored;
        for (size_t i = 0; i < got.size(); i++)
            ASSERT_TRUE(expected[i].queryIdx == got[i].queryIdx && expected[i].imgIdx == got[i].imgIdx &&
                        expected[i].trainIdx == got[i].trainIdx && expected[i].distance == got[i].distance)
                << stored << ", match " << i;
        // The trees are in the data file: a model that says they are not is refused, and so is
        // one that says they are where they are not.
        std::string lying = text;
        lying.replace(at, stored.size(), removed ? "kdTrees: 1" : "kdTrees: 0");
        std::ofstream(path) << lying;
        EXPECT_THROW(HoughRecognizer::load(path), cv::Exception) << stored;
        removeModel(path);
    }
}

// A model of format 5 kept its FAISS index in a file of its own (a header line, then the
// index's bytes; the model named it and held its checksum): it still loads.
TEST(Recog3D_HoughRecognizer, model_with_a_faiss_index_file_of_format_5_loads)
{
    if (!faissRefusedUnlessBuilt())
        return;
    const TwoObjects scene;
    Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "Flat");
    std::vector<Detection> expected, got;
    rec->recognize(scene.query, expected);
    std::string text = modelString(rec);
    // The index's bytes move from the model to the file.
    std::vector<uchar> bytes;
    {
        FileStorage in(text, FileStorage::READ | FileStorage::MEMORY);
        const FileNode raw = in[rec->getDefaultName()]["database"]["indexData"]["bytes"];
        ASSERT_TRUE(raw.isSeq());
        bytes.resize(raw.size());
        raw.readRaw("u", bytes.data(), bytes.size());
    }
    const size_t from = text.find("bytes: ["), to = text.find(']', from);
    ASSERT_NE(std::string::npos, to);
    const std::string path = cv::tempfile(".yml"), file = path + ".1234.faiss";
    const std::string name = file.substr(file.find_last_of('/') + 1);
    text.replace(from, to + 1 - from, "file: \"" + name + "\"");
    std::ofstream(path) << text;
    std::ofstream(file, std::ios::binary) << "recog3d FAISS index 1\n"
                                          << std::string(bytes.begin(), bytes.end());
    Ptr<HoughRecognizer> back = HoughRecognizer::load(path);
    EXPECT_TRUE(back->getDatabase()->isTrained());
    back->recognize(scene.query, got);
    expectSameDetections(expected, got, "format 5");
    // Saved again, the model has a data file, and the old index file is gone.
    back->save(path);
    EXPECT_EQ(1u, dataFilesOf(path).size());
    EXPECT_FALSE(utils::fs::exists(file));
    removeModel(path);
}

// A save that fails after writing the data file (its target is a folder, which the written
// model cannot replace) removes that file and leaves the other models' data files alone.
TEST(Recog3D_HoughRecognizer, failed_save_removes_its_data_file)
{
    const TwoObjects scene;
    Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "");
    const std::string path = cv::tempfile(".yml"), folder = cv::tempfile();
    rec->save(path);
    const std::vector<String> before = dataFilesOf(path);
    ASSERT_EQ(1u, before.size());
    ASSERT_TRUE(utils::fs::createDirectory(folder));
    EXPECT_THROW(rec->save(folder), cv::Exception);
    EXPECT_TRUE(dataFilesOf(folder).empty());
    EXPECT_EQ(before, dataFilesOf(path));
    EXPECT_EQ(3, HoughRecognizer::load(path)->getDatabase()->getNumViews());
    utils::fs::remove_all(folder);
    removeModel(path);
}

// A model whose database names a FAISS engine but holds no index (its views keep their
// descriptors): a build with FAISS builds that engine at load; a build without FAISS refuses
// the model with StsNotImplemented.
TEST(Recog3D_HoughRecognizer, model_naming_a_faiss_engine)
{
    RECOG3D_REQUIRE_IMAGE(boxPath, "box.png");
    RECOG3D_REQUIRE_IMAGE(scenePath, "box_in_scene.png");
    Ptr<HoughRecognizer> rec = HoughRecognizer::create();
    rec->addView(imread(boxPath, IMREAD_GRAYSCALE), "box");
    rec->train();
    std::string text = modelString(rec);
    const std::string kdTree = "indexDescription: \"\"";
    const size_t at = text.find(kdTree);
    ASSERT_NE(std::string::npos, at) << text.substr(0, 2000);
    text.replace(at, kdTree.size(), "indexDescription: Flat");
    if (faissRefusedUnlessBuilt())
    {
        Ptr<HoughRecognizer> back = HoughRecognizer::loadFromString(text);
        EXPECT_EQ("Flat", back->getDatabase()->getIndex());
        std::vector<Detection> dets;
        back->recognize(imread(scenePath, IMREAD_GRAYSCALE), dets);
        ASSERT_FALSE(dets.empty());
        EXPECT_EQ("box", dets[0].label);
        return;
    }
    try
    {
        HoughRecognizer::loadFromString(text);
        ADD_FAILURE() << "a build without FAISS loaded a model of a FAISS engine";
    }
    catch (const cv::Exception& e)
    {
        EXPECT_EQ(Error::StsNotImplemented, e.code) << e.err;
    }
}

}} // namespace
