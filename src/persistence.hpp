// This file is part of the recog3d module. It is subject to the license terms
// in the LICENSE file found in the top-level directory of this distribution.
//
// FileStorage helpers: every recog3d object writes its name and a format
// version first; readers accept missing optional keys and fail loudly on a
// wrong name, a newer version or a required key of the wrong type.
#ifndef OPENCV_RECOG3D_PERSISTENCE_HPP
#define OPENCV_RECOG3D_PERSISTENCE_HPP

#include "precomp.hpp"

#include <cctype>

namespace cv {
namespace recog3d {

inline void writeFormatHeader(FileStorage& fs, const String& name, int version)
{
    fs << "name" << name << "format_version" << version;
}

//! Accepts a node written by writeFormatHeader() with the same name and a version not newer than ours.
inline void checkFormatHeader(const FileNode& fn, const String& name, int version)
{
    if (fn.empty() || !fn.isMap())
        CV_Error_(Error::StsParseError, ("%s: expected a map node", name.c_str()));
    const FileNode n = fn["name"];
    if (!n.empty() && (!n.isString() || (String)n != name))
        CV_Error_(Error::StsParseError, ("%s: the node holds '%s'", name.c_str(), n.isString() ? ((String)n).c_str() : "?"));
    const FileNode v = fn["format_version"];
    if (v.empty() || !v.isInt())
        CV_Error_(Error::StsParseError, ("%s: missing or non-integer format_version", name.c_str()));
    if ((int)v < 1 || (int)v > version)
        CV_Error_(Error::StsParseError, ("%s: format_version %d is not supported (this build reads 1..%d)",
                                         name.c_str(), (int)v, version));
}

template <typename T> inline bool nodeHasType(const FileNode& n, const T*)
{
    return n.isMap() || n.isSeq();
}
//! An empty sequence is a none node in XML (an empty element).
template <typename T> inline bool nodeHasType(const FileNode& n, const std::vector<T>*)
{
    return n.isSeq() || n.isNone();
}
inline bool nodeHasType(const FileNode& n, const int*) { return n.isInt(); }
inline bool nodeHasType(const FileNode& n, const bool*) { return n.isInt(); }
inline bool nodeHasType(const FileNode& n, const double*) { return n.isReal() || n.isInt(); }
inline bool nodeHasType(const FileNode& n, const String*) { return n.isString(); }
inline bool nodeHasType(const FileNode& n, const Size*) { return n.isSeq() && n.size() == 2; }
inline bool nodeHasType(const FileNode& n, const Mat*) { return n.isMap() || n.isNone(); }
inline bool nodeHasType(const FileNode& n, const Matx33d*) { return n.isSeq() && n.size() == 9; }
inline bool nodeHasType(const FileNode& n, const std::vector<double>*)
{
    if (!n.isSeq())
        return false;
    for (FileNodeIterator it = n.begin(); it != n.end(); ++it)
        if (!(*it).isReal() && !(*it).isInt())
            return false;
    return true;
}

inline void readValue(const FileNode& n, bool& v)
{
    int i = 0;
    n >> i;
    v = i != 0;
}
template <typename T> inline void readValue(const FileNode& n, T& v) { n >> v; }
/** A matrix node is checked before OpenCV reads it: FileStorage allocates rows x cols
from the header first, so a corrupt header asked for terabytes (found by fuzzing). */
inline void readValue(const FileNode& n, Mat& m)
{
    m.release();
    if (n.isNone())
        return;
    const FileNode rows = n["rows"], cols = n["cols"], dt = n["dt"], data = n["data"];
    // An empty matrix: XML writes its data as an empty element (a none node), YAML and JSON as [].
    if (!rows.isInt() || !cols.isInt() || !dt.isString() || !(data.isSeq() || data.isNone()))
        CV_Error(Error::StsParseError, "a matrix needs integer 'rows' and 'cols', a 'dt' string and a 'data' sequence");
    const String type = (String)dt;
    int channels = 0;
    size_t i = 0;
    while (i < type.size() && type[i] >= '0' && type[i] <= '9' && channels < 1000)
        channels = channels * 10 + (type[i++] - '0');
    channels = std::max(channels, 1);
    const double claimed = (double)(int)rows * (int)cols * channels;
    if ((int)rows < 0 || (int)cols < 0 || i >= type.size() || claimed != (double)(data.isSeq() ? data.size() : 0))
        CV_Error_(Error::StsParseError, ("a matrix claims %d x %d x %d elements and holds %d", (int)rows, (int)cols,
                                         channels, data.isSeq() ? (int)data.size() : 0));
    n >> m;
}
inline void readValue(const FileNode& n, Matx33d& v)
{
    std::vector<double> a;
    n >> a;
    for (int i = 0; i < 9; i++)
        v.val[i] = a[i];
}

//! Reads `key` when present; a present key of the wrong type is an error.
template <typename T> inline void readOptional(const FileNode& fn, const char* key, T& value)
{
    const FileNode n = fn[key];
    if (n.empty() || n.isNone())
        return;
    if (!nodeHasType(n, &value))
        CV_Error_(Error::StsParseError, ("'%s' has the wrong type", key));
    readValue(n, value);
}

//! `key`'s value when present (checked as readOptional() does), else `fallback`.
template <typename T> inline T readOr(const FileNode& fn, const char* key, T fallback)
{
    readOptional(fn, key, fallback);
    return fallback;
}

template <typename T> inline void readRequired(const FileNode& fn, const char* key, T& value)
{
    const FileNode n = fn[key];
    if (n.empty())
        CV_Error_(Error::StsParseError, ("missing required key '%s'", key));
    if (!nodeHasType(n, &value))
        CV_Error_(Error::StsParseError, ("'%s' has the wrong type", key));
    readValue(n, value);
}

/** A setter's check: `value` when `valid`, else a cv::Exception (StsOutOfRange) that gives `rule`
and the value. A read() that goes through the setters checks what it reads the same way. */
template <typename T> inline T checkedValue(T value, bool valid, const char* rule)
{
    if (!valid)
        CV_Error_(Error::StsOutOfRange, ("%s (got %s)", rule, std::to_string(value).c_str()));
    return value;
}

/** A parameter's getter getName() and its setter setName(value), which stores `value` when
`valid` (an expression in `value`) holds and otherwise throws as checkedValue() does: the
check has one home, and read() reaches it by calling the setter. */
#define RECOG3D_PARAMETER(Type, Name, member, valid, rule)                                                  \
    Type get##Name() const CV_OVERRIDE { return member; }                                                   \
    void set##Name(Type value) CV_OVERRIDE { member = checkedValue(value, valid, rule); }

//! A parameter's key in a model file: its accessors' Name with a lower-case first letter.
inline String parameterKey(const char* name)
{
    String key = name;
    key[0] = (char)std::tolower((unsigned char)key[0]);
    return key;
}

/** The parameters of an Algorithm, each in one place: `LIST(CHECKED, OWN)` is a macro that
calls CHECKED(Type, Name, member, valid, rule) for each parameter whose getter and checked
setter RECOG3D_PARAMETER defines, and OWN(Type, Name, member, setter) for each whose
accessors the class writes itself (read() gives its value to `setter`). Defines the
RECOG3D_PARAMETER accessors, and write() and read(): write() writes every member under its
parameterKey() after a format header of `version`. read() gives each key's value (the
member's own when the key is missing) to the setter, so it checks what it reads as the
setters do; it has the strong guarantee: it reads into a copy, which replaces the object only
when every value is taken, and a throw leaves the object as it was. */
#define RECOG3D_PERSISTED_PARAMETERS(LIST, version)                                                          \
    LIST(RECOG3D_PARAMETER, RECOG3D_OWN_ACCESSORS)                                                           \
    void write(FileStorage& fs) const CV_OVERRIDE                                                            \
    {                                                                                                        \
        writeFormatHeader(fs, getDefaultName(), version);                                                    \
        LIST(RECOG3D_WRITE_CHECKED, RECOG3D_WRITE_OWN)                                                       \
    }                                                                                                        \
    void read(const FileNode& fn) CV_OVERRIDE                                                                \
    {                                                                                                        \
        checkFormatHeader(fn, getDefaultName(), version);                                                    \
        auto next = *this;                                                                                   \
        LIST(RECOG3D_READ_CHECKED, RECOG3D_READ_OWN)                                                         \
        *this = next;                                                                                        \
    }
#define RECOG3D_OWN_ACCESSORS(Type, Name, member, setter)
#define RECOG3D_WRITE_OWN(Type, Name, member, setter) fs << parameterKey(#Name) << member;
#define RECOG3D_WRITE_CHECKED(Type, Name, member, valid, rule) RECOG3D_WRITE_OWN(Type, Name, member, set##Name)
#define RECOG3D_READ_OWN(Type, Name, member, setter) next.setter(readOr(fn, parameterKey(#Name).c_str(), next.member));
#define RECOG3D_READ_CHECKED(Type, Name, member, valid, rule) RECOG3D_READ_OWN(Type, Name, member, set##Name)

inline void writeMatx(FileStorage& fs, const char* key, const Matx33d& M)
{
    fs << key << "[:";
    for (int i = 0; i < 9; i++)
        fs << M.val[i];
    fs << "]";
}

} // namespace recog3d
} // namespace cv

#endif
