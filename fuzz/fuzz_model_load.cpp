// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// Model loading, structure-aware: a small trained model is re-emitted through
// cv::FileStorage with fuzzer-chosen damage (nodes dropped, scalars replaced by other
// types or extreme values, maps and sequences emptied), in YAML, JSON or XML, and
// loaded with HoughRecognizer::loadFromString(); a model that loads is queried once.
// The input's first byte picks the model: below 0x80 the model of Algorithm::write(),
// everything inside it; else the model of HoughRecognizer::save(), whose views and
// kd-trees are in its data file (intact; the damaged model names it by its path).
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

cv::FileStorage* references[2] = { 0, 0 };  // written inside, saved beside its data file
const cv::FileStorage* reference = 0;        // the one of this input
std::string savedModel;

void removeSavedModel()
{
    std::vector<cv::String> files;
    cv::glob(savedModel + ".*.data", files, false);
    files.push_back(savedModel);
    for (const cv::String& f : files)
        std::remove(f.c_str());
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
    savedModel = cv::tempfile(".yml");
    std::atexit(removeSavedModel);
    rec->save(savedModel);
    references[1] = new cv::FileStorage(savedModel, cv::FileStorage::READ);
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
    reference = references[size > 0 && data[0] >= 0x80];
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
