// Helpers shared by the recog3d samples: CSV files of the dataset format
// (header row, comma-separated, optional double quotes), paths, JSON text,
// small matrix files.
#ifndef RECOG3D_SAMPLE_COMMON_HPP
#define RECOG3D_SAMPLE_COMMON_HPP

#include <opencv2/recog3d.hpp>

#include <cmath>
#include <initializer_list>
#include <fstream>
#include <map>
#include <sstream>
#include <string>
#include <vector>

namespace recog3d_samples {

typedef std::map<std::string, std::string> CsvRow;

/** Prints the usage when --help is given or a required key is missing. Returns the exit
code to leave with (0 after --help, 1 for a missing key), or -1 to go on. */
inline int helpExitCode(const cv::CommandLineParser& parser, std::initializer_list<const char*> required)
{
    bool missing = false;
    for (const char* key : required)
        missing = missing || !parser.has(key);
    if (!parser.has("help") && !missing)
        return -1;
    parser.printMessage();
    return parser.has("help") ? 0 : 1;
}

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

//! A CSV cell, quoted when it holds a comma or a quote.
inline std::string csvField(const std::string& s)
{
    if (s.find_first_of(",\"\n") == std::string::npos)
        return s;
    std::string o = "\"";
    for (char c : s)
        o += c == '"' ? std::string("\"\"") : std::string(1, c);
    return o + "\"";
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

inline std::string jsonString(const std::string& s)
{
    return "\"" + jsonEscape(s) + "\"";
}

//! A JSON number, or null for NaN / infinity.
inline std::string jsonNumber(double v)
{
    if (!std::isfinite(v))
        return "null";
    std::ostringstream o;
    o.precision(6);
    o << v;
    return o.str();
}

//! Wall-clock milliseconds, for the tools' timings.
inline double nowMs()
{
    return cv::getTickCount() * 1000. / cv::getTickFrequency();
}

inline const char* methodName(int m)
{
    return m == cv::RECOG3D_LOWE ? "lowe" : m == cv::RECOG3D_HOMOGRAPHY ? "homography" : "homography3d";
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

} // namespace recog3d_samples

#endif
