// Helpers of the recog3d samples (and the tools in tools/): both option forms on the
// command line, CSV files of the dataset format (header row, comma-separated, optional
// double quotes), paths, small matrix files, and the two-view picture of the paper's
// Figure 4.
#ifndef RECOG3D_SAMPLE_COMMON_HPP
#define RECOG3D_SAMPLE_COMMON_HPP

#include <opencv2/recog3d.hpp>
#include <opencv2/imgcodecs.hpp>
#include <opencv2/imgproc.hpp>

#include <algorithm>
#include <cmath>
#include <initializer_list>
#include <fstream>
#include <iostream>
#include <map>
#include <set>
#include <sstream>
#include <string>
#include <vector>

namespace recog3d_samples {

typedef std::map<std::string, std::string> CsvRow;

/** OpenCV's CommandLineParser reads only `--key=value`; `--key value` would make the key a
flag and `value` a positional argument. Rewrites argv so that both forms work: a named key of
`keys` (a CommandLineParser key string) other than help takes the next argument as its value.
An option that `keys` does not name, or a key without its value, is an error: parse() prints
which, with a pointer to --help, and returns false. */
class ArgvWithValues
{
public:
    bool parse(int argc, char** argv, const char* keys)
    {
        std::string error;
        if (rewrite(argc, argv, keys, error))
            return true;
        std::cerr << error << " (see --help)" << std::endl;
        rewrite(argc > 0 ? 1 : 0, argv, keys, error);  // argv[0] alone, for a parser built anyway
        return false;
    }
    int argc() const { return (int)args_.size(); }
    char** argv() { return ptrs_.data(); }
    //! The arguments that are not options, in their order.
    const std::vector<std::string>& positional() const { return positional_; }

private:
    bool rewrite(int argc, char** argv, const char* keys, std::string& error)
    {
        std::set<std::string> valued, flags;
        std::string all(keys);
        for (size_t open = all.find('{'); open != std::string::npos; open = all.find('{', open + 1))
        {
            const size_t bar = all.find('|', open);
            if (bar == std::string::npos)
                break;
            std::stringstream names(all.substr(open + 1, bar - open - 1));
            std::vector<std::string> list;
            for (std::string n; names >> n;)
                list.push_back(n);
            const bool isHelp = std::find(list.begin(), list.end(), "help") != list.end();
            for (const std::string& n : list)
                if (n[0] != '@')
                    (isHelp ? flags : valued).insert(n);
        }
        args_.assign(argv, argv + (argc > 0 ? 1 : 0));
        positional_.clear();
        for (int i = 1; i < argc; i++)
        {
            const std::string a = argv[i];
            if (a.size() < 2 || a[0] != '-' || (a[1] >= '0' && a[1] <= '9'))
            {
                args_.push_back(a);
                positional_.push_back(a);
                continue;
            }
            const std::string body = a.substr(a[1] == '-' ? 2 : 1);
            const size_t eq = body.find('=');
            const std::string key = body.substr(0, eq);
            if (flags.count(key))
            {
                args_.push_back(a);
                continue;
            }
            if (!valued.count(key))
            {
                error = "unknown option " + a;
                return false;
            }
            if (eq != std::string::npos)
                args_.push_back("--" + body);
            else if (i + 1 < argc)
                args_.push_back("--" + key + "=" + argv[++i]);
            else
            {
                error = "option --" + key + " needs a value";
                return false;
            }
        }
        ptrs_.clear();
        for (std::string& s : args_)
            ptrs_.push_back(&s[0]);
        ptrs_.push_back(nullptr);
        return true;
    }

    std::vector<std::string> args_, positional_;
    std::vector<char*> ptrs_;
};

//! The usage, and the two option forms that ArgvWithValues accepts.
inline void printUsage(const cv::CommandLineParser& parser)
{
    parser.printMessage();
    std::cout << "Options take their value as --key=value or as --key value." << std::endl;
}

/** Prints the usage when --help is given or a required key is missing. Returns the exit
code to leave with (0 after --help, 1 for a missing key), or -1 to go on. */
inline int helpExitCode(const cv::CommandLineParser& parser, std::initializer_list<const char*> required)
{
    bool missing = false;
    for (const char* key : required)
        missing = missing || !parser.has(key);
    if (!parser.has("help") && !missing)
        return -1;
    printUsage(parser);
    return parser.has("help") ? 0 : 1;
}

/** A program's command line: ArgvWithValues, then the CommandLineParser over its result.
exitCode is what to leave with before doing anything: 1 after a bad option, as
helpExitCode() for --help or a missing `required` key, -1 to go on. */
class CommandLine
{
    ArgvWithValues args_;
    const bool parsed_;

public:
    cv::CommandLineParser parser;
    int exitCode;

    CommandLine(int argc, char** argv, const char* keys, const std::string& about,
                std::initializer_list<const char*> required = {})
        : parsed_(args_.parse(argc, argv, keys)), parser(args_.argc(), args_.argv(), keys)
    {
        parser.about(about);
        exitCode = parsed_ ? helpExitCode(parser, required) : 1;
    }
    //! The arguments that are not options, in their order.
    const std::vector<std::string>& positional() const { return args_.positional(); }
};

inline std::vector<std::string> splitCsvLine(const std::string& line)
{
    std::vector<std::string> fields(1);
    bool quoted = false;
    for (size_t i = 0; i < line.size(); i++)
    {
        const char c = line[i];
        if (c == '"')
        {
            if (quoted && i + 1 < line.size() && line[i + 1] == '"')
                fields.back() += line[++i];
            else
                quoted = !quoted;
        }
        else if (c == ',' && !quoted)
            fields.emplace_back();
        else if (c != '\r')
            fields.back() += c;
    }
    return fields;
}

//! Rows of a CSV file with a header, keyed by column name; missing cells are empty.
inline std::vector<CsvRow> readCsv(const std::string& path)
{
    std::ifstream in(path);
    if (!in)
        CV_Error(cv::Error::StsError, "cannot open " + path);
    std::string line;
    if (!std::getline(in, line))
        CV_Error(cv::Error::StsParseError, path + " is empty (a header row is required)");
    const std::vector<std::string> header = splitCsvLine(line);
    std::vector<CsvRow> rows;
    while (std::getline(in, line))
    {
        if (line.empty() || line == "\r")
            continue;
        const std::vector<std::string> f = splitCsvLine(line);
        CsvRow row;
        for (size_t k = 0; k < header.size(); k++)
            row[header[k]] = k < f.size() ? f[k] : std::string();
        rows.push_back(row);
    }
    return rows;
}

inline std::string dirname(const std::string& path)
{
    const size_t slash = path.find_last_of("/\\");
    return slash == std::string::npos ? std::string(".") : path.substr(0, slash);
}

inline std::string stem(const std::string& path)
{
    const size_t slash = path.find_last_of("/\\");
    std::string name = slash == std::string::npos ? path : path.substr(slash + 1);
    const size_t dot = name.find_last_of('.');
    return dot == std::string::npos ? name : name.substr(0, dot);
}

inline std::string joinPath(const std::string& dir, const std::string& rel)
{
    if (rel.empty() || rel[0] == '/')
        return rel;
    return dir + "/" + rel;
}

inline std::string jsonEscape(const std::string& s)
{
    std::string o;
    for (char c : s)
    {
        if (c == '"' || c == '\\')
            o += '\\';
        if (c == '\n')
            o += "\\n";
        else
            o += c;
    }
    return o;
}

//! Wall-clock milliseconds, for the tools' timings.
inline double nowMs()
{
    return cv::getTickCount() * 1000. / cv::getTickFrequency();
}

inline const char* methodName(int m)
{
    return m == cv::RECOG3D_LOWE             ? "lowe"
           : m == cv::RECOG3D_HOMOGRAPHY     ? "homography"
           : m == cv::RECOG3D_HOMOGRAPHY_3D ? "homography3d"
                                             : "combined";
}

/** Reads a 3x3 matrix: nine numbers (row-major) in a text file, or the first top-level
node of an OpenCV FileStorage file (.xml, .yml, .yaml, .json, optionally .gz). */
inline cv::Matx33d readMatrixFile(const std::string& path)
{
    for (const char* ext : { ".xml", ".yml", ".yaml", ".json", ".xml.gz", ".yml.gz" })
    {
        const std::string e(ext);
        if (path.size() > e.size() && path.compare(path.size() - e.size(), e.size(), e) == 0)
        {
            cv::FileStorage fs(path, cv::FileStorage::READ);
            cv::Mat m;
            if (fs.isOpened())
                fs.getFirstTopLevelNode() >> m;
            if (m.rows != 3 || m.cols != 3 || m.channels() != 1)
                CV_Error(cv::Error::StsParseError, path + ": expected a 3x3 matrix as the first node");
            cv::Mat d;
            m.convertTo(d, CV_64F);
            return cv::Matx33d(d.clone().ptr<double>());
        }
    }
    std::ifstream in(path);
    if (!in)
        CV_Error(cv::Error::StsError, "cannot open " + path);
    cv::Matx33d M;
    for (int i = 0; i < 9; i++)
        if (!(in >> M.val[i]))
            CV_Error(cv::Error::StsParseError, path + ": expected nine numbers (a 3x3 matrix)");
    return M;
}

struct View
{
    std::string path, label;
};

//! train.csv (image,label; paths relative to its folder) or one image, labelled by its file stem.
inline std::vector<View> readTrain(const std::string& train)
{
    std::vector<View> views;
    if (train.size() > 4 && train.substr(train.size() - 4) == ".csv")
    {
        for (const CsvRow& row : readCsv(train))
        {
            View v;
            v.path = joinPath(dirname(train), row.at("image"));
            v.label = row.count("label") && !row.at("label").empty() ? row.at("label") : stem(v.path);
            views.push_back(v);
        }
    }
    else
        views.push_back(View{ train, stem(train) });
    return views;
}

//! The RecognitionMethod named lowe, homography, homography3d or combined; throws for another name.
inline int methodFromName(const std::string& name)
{
    for (int m : { cv::RECOG3D_LOWE, cv::RECOG3D_HOMOGRAPHY, cv::RECOG3D_HOMOGRAPHY_3D, cv::RECOG3D_COMBINED })
        if (name == methodName(m))
            return m;
    CV_Error(cv::Error::StsBadArg, "unknown --method " + name);
}

//! Adds `views` to `rec` (to train after); returns their images.
inline std::vector<cv::Mat> addViews(cv::HoughRecognizer& rec, const std::vector<View>& views)
{
    std::vector<cv::Mat> images;
    for (const View& v : views)
    {
        images.push_back(cv::imread(v.path, cv::IMREAD_GRAYSCALE));
        if (images.back().empty())
            CV_Error(cv::Error::StsError, "cannot read training view " + v.path);
        rec.addView(images.back(), v.label);
    }
    return images;
}

//! Draws the training view's outline mapped into the image by the detection, and its label.
inline void drawOutline(cv::Mat& canvas, cv::Size viewSize, const cv::Detection& d, const cv::Scalar& colour)
{
    const std::vector<cv::Point2f> corners = { cv::Point2f(0, 0), cv::Point2f((float)viewSize.width - 1, 0),
                                               cv::Point2f((float)viewSize.width - 1, (float)viewSize.height - 1),
                                               cv::Point2f(0, (float)viewSize.height - 1) };
    std::vector<cv::Point2f> projected;
    cv::perspectiveTransform(corners, projected, cv::Mat(d.transform));
    std::vector<cv::Point> poly;
    for (const cv::Point2f& p : projected)
        poly.push_back(cv::Point(cvRound(p.x), cvRound(p.y)));
    cv::polylines(canvas, poly, true, colour, 3, cv::LINE_AA);
    cv::putText(canvas, d.label, poly[0] + cv::Point(5, 20), cv::FONT_HERSHEY_SIMPLEX, 0.6, colour, 2);
}

/** The query with a detection's outline, beside the view with the inliers joined when the view's
image is known (a saved model holds no images: then the query alone). */
inline cv::Mat drawDetection(const cv::Mat& query, const std::vector<cv::KeyPoint>& queryKps, const cv::Mat& view,
                             const cv::ViewDatabase& db, const cv::Detection& d)
{
    cv::Mat canvas;
    if (view.empty())
        cv::cvtColor(query, canvas, cv::COLOR_GRAY2BGR);
    else  // drawMatches draws image 1 left (the query) and image 2 right (the view)
        cv::drawMatches(query, queryKps, view, db.viewKeypoints()[d.view], d.inliers, canvas, cv::Scalar(0, 255, 0),
                        cv::Scalar::all(-1), std::vector<char>(), cv::DrawMatchesFlags::NOT_DRAW_SINGLE_POINTS);
    drawOutline(canvas, db.viewSizes()[d.view], d, cv::Scalar(0, 0, 255));
    return canvas;
}

//! What a pair's picture shows: inliers of H1 (a1 -> b1) and H2 (a2 -> b2), F when 3D-verified.
struct Figure
{
    std::vector<cv::Point2d> a1, b1, a2, b2;
    bool hasF = false;
    cv::Matx33d F;
};

//! cv::imwrite() that throws a cv::Exception naming the file when nothing was written.
inline void writeImage(const std::string& path, const cv::Mat& image)
{
    if (!cv::imwrite(path, image))
        CV_Error(cv::Error::StsError, "cannot write " + path);
}

//! Writes `text` to `path`; throws a cv::Exception naming the file when it cannot.
inline void writeTextFile(const std::string& path, const std::string& text)
{
    std::ofstream out(path);
    out << text;
    out.close();
    if (!out)
        CV_Error(cv::Error::StsError, "cannot write " + path);
}

inline void drawFigure(const cv::Mat& im1, const cv::Mat& im2, const Figure& fig, const std::string& path)
{
    const std::vector<cv::Point2d>&a1 = fig.a1, &b1 = fig.b1, &a2 = fig.a2, &b2 = fig.b2;
    const cv::Matx33d* F = fig.hasF ? &fig.F : 0;
    cv::Mat c1, c2, canvas;
    cv::cvtColor(im1, c1, cv::COLOR_GRAY2BGR);
    cv::cvtColor(im2, c2, cv::COLOR_GRAY2BGR);
    const int h = std::max(c1.rows, c2.rows);
    canvas = cv::Mat(h, c1.cols + c2.cols, CV_8UC3, cv::Scalar::all(0));
    c1.copyTo(canvas(cv::Rect(0, 0, c1.cols, c1.rows)));
    c2.copyTo(canvas(cv::Rect(c1.cols, 0, c2.cols, c2.rows)));
    const cv::Point2d off(c1.cols, 0);
    auto draw = [&](const std::vector<cv::Point2d>& a, const std::vector<cv::Point2d>& b, const cv::Scalar& col) {
        for (size_t i = 0; i < a.size(); i++)
        {
            cv::circle(canvas, a[i], 3, col, 1, cv::LINE_AA);
            cv::circle(canvas, b[i] + off, 3, col, 1, cv::LINE_AA);
            if (i % 8 == 0)
                cv::line(canvas, a[i], b[i] + off, col, 1, cv::LINE_AA);
        }
    };
    draw(a1, b1, cv::Scalar(0, 200, 0));
    draw(a2, b2, cv::Scalar(0, 0, 230));
    if (F)
    {
        // A few epipolar lines in image 2 through inliers of H1 and H2.
        std::vector<cv::Point2d> src(a1.begin(), a1.begin() + std::min<size_t>(a1.size(), 4));
        src.insert(src.end(), a2.begin(), a2.begin() + std::min<size_t>(a2.size(), 4));
        for (const cv::Point2d& s : src)
        {
            const cv::Vec3d l = (*F) * cv::Vec3d(s.x, s.y, 1);
            if (std::abs(l[1]) < 1e-12)
                continue;
            const cv::Point2d p0(0, -l[2] / l[1]), p1(c2.cols - 1, -(l[2] + l[0] * (c2.cols - 1)) / l[1]);
            cv::line(canvas, p0 + off, p1 + off, cv::Scalar(255, 160, 0), 1, cv::LINE_AA);
        }
    }
    cv::putText(canvas, "H1 inliers", cv::Point(10, 25), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 200, 0), 2);
    cv::putText(canvas, "H2 inliers", cv::Point(10, 50), cv::FONT_HERSHEY_SIMPLEX, 0.7, cv::Scalar(0, 0, 230), 2);
    if (F)
        cv::putText(canvas, "epipolar lines", cv::Point(10, 75), cv::FONT_HERSHEY_SIMPLEX, 0.7,
                    cv::Scalar(255, 160, 0), 2);
    writeImage(path, canvas);
}

} // namespace recog3d_samples

#endif
