// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Model loading, structure-aware: a small trained model is re-emitted through
// cv::FileStorage with fuzzer-chosen damage (nodes dropped, scalars replaced by other
// types or extreme values, maps and sequences emptied), in YAML, JSON or XML, and
// loaded with HoughRecognizer::loadFromString(); a model that loads is queried once.
// The input's first byte picks the model: below 0x80 the model of Algorithm::write(),
// everything inside it; else a model of HoughRecognizer::save(), whose views and
// kd-trees are in its data file (intact; the damaged model names it by its path), or from
// 0xc0 on, in a build with FAISS, the views, a FAISS index and the index trained apart
// (ViewDatabase::trainIndex()) that its data file holds.
// The files are well-formed, so what is fuzzed is recog3d's read(), not OpenCV's
// parser: byte-level fuzzing of OpenCV 4.6's parser finds its own defects (see
// fuzz/opencv_parser_defects/ and doc/robustness.md).
#include "fuzz_common.hpp"

#include <opencv2/features2d.hpp>
#include <opencv2/imgproc.hpp>

#include <climits>
#include <cstdio>
#include <cstdlib>
#include <string>
#include <vector>

using namespace recog3d_fuzz;

namespace {

// Written inside; saved beside its data file; saved with a FAISS index trained apart (else the second).
cv::FileStorage* references[3] = { 0, 0, 0 };
const cv::FileStorage* reference = 0;  // the one of this input
std::string savedModels[2];

void removeSavedModels()
{
    for (const std::string& model : savedModels)
    {
        std::vector<cv::String> files;
        cv::glob(model + ".*.data", files, false);
        files.push_back(model);
        for (const cv::String& f : files)
            std::remove(f.c_str());
    }
}

void emitValue(cv::FileStorage& out, FuzzedDataProvider& in)
{
    switch (in.ConsumeIntegralInRange<int>(0, 5))
    {
    case 0: out << in.ConsumeIntegral<int>(); break;
    case 1: out << (in.ConsumeBool() ? INT_MAX : -1); break;
    case 2: out << anyDouble(in, -1e3, 1e3); break;
    case 3: out << "s" + in.ConsumeRandomLengthString(16); break;  // never "{", "[", "}", "]": those open/close nodes
    case 4: out << "{" << "x" << 1 << "}"; break;
    default: out << "[" << "]"; break;
    }
}

void emit(cv::FileStorage& out, const cv::FileNode& node, FuzzedDataProvider& in, const std::string& key)
{
    // Mostly keep (0-11): damage is rare enough that deep nodes are reached intact.
    const int action = in.ConsumeIntegralInRange<int>(0, 15);
    if (action == 12 && !key.empty())
        return;  // dropped
    if (!key.empty())
        out << key;
    if (action >= 13)
    {
        emitValue(out, in);
        return;
    }
    if (node.isMap() || node.isSeq())
    {
        const bool map = node.isMap();
        out << (map ? "{" : "[");
        if (action != 11)  // 11: emptied
            for (cv::FileNodeIterator it = node.begin(); it != node.end(); ++it)
                emit(out, *it, in, map ? (*it).name() : std::string());
        out << (map ? "}" : "]");
    }
    else if (node.isInt())
        out << (int)node;
    else if (node.isReal())
        out << (double)node;
    else if (node.isString())
        out << (std::string)node;
    else
        out << "[" << "]";
}

//! The reference model re-emitted with the damage `in` decides (none once `in` is empty).
std::string damagedModel(FuzzedDataProvider& in)
{
    static const char* formats[] = { ".yml", ".json", ".xml" };
    cv::FileStorage out(formats[in.ConsumeIntegralInRange<int>(0, 2)], cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    const cv::FileNode root = reference->getFirstTopLevelNode();
    out << root.name() << "{";
    for (cv::FileNodeIterator it = root.begin(); it != root.end(); ++it)
        emit(out, *it, in, (*it).name());
    out << "}";
    return out.releaseAndGetString();
}

} // namespace

extern "C" int LLVMFuzzerInitialize(int*, char***)
{
    cv::RNG rng(7);
    cv::Mat texture(120, 160, CV_8U);
    rng.fill(texture, cv::RNG::UNIFORM, 0, 255);
    cv::GaussianBlur(texture, texture, cv::Size(0, 0), 1.5);
    cv::Ptr<cv::HoughRecognizer> rec = cv::HoughRecognizer::create(cv::SIFT::create(6));
    rec->addView(texture, "texture");
    rec->train();
    cv::FileStorage fs(".yml", cv::FileStorage::WRITE | cv::FileStorage::MEMORY);
    fs << rec->getDefaultName() << "{";
    rec->write(fs);
    fs << "}";
    references[0] = new cv::FileStorage(fs.releaseAndGetString(), cv::FileStorage::READ | cv::FileStorage::MEMORY);
    savedModels[0] = cv::tempfile(".yml");
    savedModels[1] = cv::tempfile(".yml");
    std::atexit(removeSavedModels);
    rec->save(savedModels[0]);
    references[1] = references[2] = new cv::FileStorage(savedModels[0], cv::FileStorage::READ);
    try
    {
        rec->getDatabase()->setIndex("IVF2,Flat");
    }
    catch (const cv::Exception&)  // no FAISS in this build
    {
    }
    if (!rec->getDatabase()->getIndex().empty())
    {
        cv::Mat sample(200, 128, CV_32F);
        rng.fill(sample, cv::RNG::UNIFORM, 0, 100);
        rec->getDatabase()->trainIndex(sample);
        rec->train();
        rec->save(savedModels[1]);
        references[2] = new cv::FileStorage(savedModels[1], cv::FileStorage::READ);
    }
    // The harness itself: an undamaged re-emission of each must load.
    for (const cv::FileStorage* r : references)
    {
        reference = r;
        FuzzedDataProvider none(0, 0);
        cv::HoughRecognizer::loadFromString(damagedModel(none), cv::SIFT::create());
    }
    return 0;
}

extern "C" int LLVMFuzzerTestOneInput(const uint8_t* data, size_t size)
{
    reference = references[size == 0 || data[0] < 0x80 ? 0 : data[0] < 0xc0 ? 1 : 2];
    FuzzedDataProvider in(data, size);
    const std::string text = damagedModel(in);

    cv::Ptr<cv::HoughRecognizer> rec;
    try
    {
        rec = cv::HoughRecognizer::loadFromString(text, cv::SIFT::create());
    }
    catch (const cv::Exception&)
    {
        return 0;
    }
    try
    {
        const std::vector<cv::KeyPoint> kps = keypoints(in, 40);
        cv::Mat desc((int)kps.size(), 128, CV_32F);
        cv::randu(desc, 0, 255);
        std::vector<cv::Detection> dets;
        rec->recognizeFeatures(kps, desc, cv::Size(640, 480), dets);
        for (const cv::Detection& d : dets)
            require(finite(d.transform) && std::isfinite(d.score));
    }
    catch (const cv::Exception&)
    {
    }
    return 0;
}
