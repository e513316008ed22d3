// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// HoughRecognizer over a FAISS index: the detections of exact search, views added after
// train(), and models that keep their index. Skipped (after checking the refusal) in a
// build without FAISS.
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
    try
    {
        ViewDatabase::create()->setIndex("Flat");
        return true;
    }
    catch (const cv::Exception& e)
    {
        EXPECT_EQ(Error::StsNotImplemented, e.code);
        return false;
    }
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

//! The index files beside the model `path` (<name>.<token>.faiss).
std::vector<String> indexFilesOf(const std::string& path)
{
    std::vector<String> found;
    glob(path + ".*.faiss", found, false);
    return found;
}

// save() puts a FAISS index in a file of its own beside the model, in every format; load()
// reads it back and rebuilds nothing (the database is read trained), with the same
// detections. Saving again replaces that file; a damaged or missing one is refused.
TEST(Recog3D_HoughRecognizer, model_keeps_its_faiss_index_beside_it)
{
    if (!faissRefusedUnlessBuilt())
        return;
    const TwoObjects scene;
    Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "HNSW16", true);
    std::vector<Detection> expected, got;
    rec->recognize(scene.query, expected);
    ASSERT_EQ(2u, expected.size());
    for (const char* ext : { ".yml", ".xml.gz", ".json" })
    {
        const std::string path = cv::tempfile(ext);
        rec->save(path);
        const std::vector<String> first = indexFilesOf(path);
        ASSERT_EQ(1u, first.size()) << ext;
        Ptr<HoughRecognizer> back = HoughRecognizer::load(path);
        EXPECT_EQ("HNSW16", back->getDatabase()->getIndex()) << ext;
        EXPECT_TRUE(back->getDatabase()->isTrained()) << ext;
        back->recognize(scene.query, got);
        expectSameDetections(expected, got, ext);
        // Saved again: one index file, the new one.
        back->save(path);
        const std::vector<String> second = indexFilesOf(path);
        ASSERT_EQ(1u, second.size()) << ext;
        EXPECT_NE(first[0], second[0]) << ext;
        HoughRecognizer::load(path)->recognize(scene.query, got);
        expectSameDetections(expected, got, ext);
        // One byte changed in the middle of the index file, then the file gone.
        {
            std::fstream f(second[0], std::ios::in | std::ios::out | std::ios::binary);
            f.seekg(0, std::ios::end);
            const std::streamoff middle = f.tellg() / 2;
            f.seekg(middle);
            const char c = (char)f.get();
            f.seekp(middle);
            f.put((char)(c ^ 0x5a));
        }
        EXPECT_THROW(HoughRecognizer::load(path), cv::Exception) << ext;
        std::remove(second[0].c_str());
        try
        {
            HoughRecognizer::load(path);
            ADD_FAILURE() << ext << ": a model without its index file loaded";
        }
        catch (const cv::Exception& e)
        {
            EXPECT_NE(std::string::npos, e.err.find(second[0].substr(second[0].find_last_of('/') + 1))) << e.err;
        }
        std::remove(path.c_str());
    }
    // Written into one FileStorage (Algorithm::write()), the model holds the index itself.
    FileStorage fs(".yml", FileStorage::WRITE | FileStorage::MEMORY);
    fs << rec->getDefaultName() << "{";
    rec->write(fs);
    fs << "}";
    HoughRecognizer::loadFromString(fs.releaseAndGetString())->recognize(scene.query, got);
    expectSameDetections(expected, got, "in memory");
}

// A save that fails after writing the index file (its target is a folder, which the written
// model cannot replace) removes that file and leaves the other models' index files alone.
TEST(Recog3D_HoughRecognizer, failed_save_removes_its_index_file)
{
    if (!faissRefusedUnlessBuilt())
        return;
    const TwoObjects scene;
    Ptr<HoughRecognizer> rec = twoObjectRecognizer(scene, Ptr<DescriptorMatcher>(), "Flat");
    const std::string path = cv::tempfile(".yml"), folder = cv::tempfile();
    rec->save(path);
    const std::vector<String> before = indexFilesOf(path);
    ASSERT_EQ(1u, before.size());
    ASSERT_TRUE(utils::fs::createDirectory(folder));
    EXPECT_THROW(rec->save(folder), cv::Exception);
    EXPECT_TRUE(indexFilesOf(folder).empty());
    EXPECT_EQ(before, indexFilesOf(path));
    EXPECT_EQ(3, HoughRecognizer::load(path)->getDatabase()->getNumViews());
    utils::fs::remove_all(folder);
    std::remove(before[0].c_str());
    std::remove(path.c_str());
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
    FileStorage fs(".yml", FileStorage::WRITE | FileStorage::MEMORY);
    fs << rec->getDefaultName() << "{";
    rec->write(fs);
    fs << "}";
    std::string text = fs.releaseAndGetString();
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
