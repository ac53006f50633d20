// What simffd checks in a mesh file before assimp reads it: the element counts an OFF or
// PLY header promises (parsed as assimp 5.2 parses them), and that an ASCII PLY holds them.
#include "mesh_checks.hpp"

#include <cctype>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <limits>
#include <sstream>

#include <assimp/ParsingUtils.h>
#include <assimp/fast_atof.h>

#include <simffd/error.hpp>

namespace simffd::app {

std::string lower_extension(const std::string& path) {
    std::string ext = std::filesystem::path(path).extension().string();
    for (char& c : ext) c = char(std::tolower((unsigned char)c));
    return ext;
}

[[noreturn]] void malformed(const std::string& path, const std::string& why) {
    throw Error("mesh file '" + path + "' is malformed: " + why);
}

namespace {

// The OFF header as assimp 5.2's OFF loader reads it: between tokens it skips blanks, line
// ends and whole '#' comment lines; "OFF" may carry the ST/C/N/4/n prefixes or be missing;
// counts are read by assimp's own strtoul10 (digits only, modulo 2^32). The same helpers
// (assimp/ParsingUtils.h, fast_atof.h) parse here, so the guard sees the counts the loader
// will allocate for.
void off_header_counts(const std::string& text, unsigned& vertices, unsigned& faces, bool& found) {
    found = false;
    const char* car = text.c_str();
    const char* const end = car + text.size();
    auto next_token = [&] {
        Assimp::SkipSpacesAndLineEnd(&car);
        while (car < end && (*car == '#' || *car == '\n' || *car == '\r')) {
            Assimp::SkipLine(&car);
            Assimp::SkipSpacesAndLineEnd(&car);
        }
    };
    next_token();
    bool has_dimension = false;
    if (end - car > 2 && car[0] == 'S' && car[1] == 'T') car += 2;
    if (end - car > 1 && car[0] == 'C') ++car;
    if (end - car > 1 && car[0] == 'N') ++car;
    if (end - car > 1 && car[0] == '4') ++car;
    if (end - car > 1 && car[0] == 'n') {
        has_dimension = true;
        ++car;
    }
    if (end - car > 3 && car[0] == 'O' && car[1] == 'F' && car[2] == 'F') {
        car += 3;
        next_token();
    } else {
        has_dimension = false;
        next_token();
        if (end - car <= 1 || *car < '0' || *car > '9') return;  // the loader refuses it
    }
    if (has_dimension) {
        Assimp::strtoul10(car, &car);
        next_token();
    }
    next_token();
    vertices = Assimp::strtoul10(car, &car);
    next_token();
    faces = Assimp::strtoul10(car, &car);
    found = true;
}

// An ASCII PLY file holds one element per line, in header order, each line with one value
// per scalar property and, per list property, a count and that many values. assimp's
// loader does not check: past the end of the file it reuses the last line (a tetrahedron
// with one face line became one triangle twice), and a short line reads as zeros. A file
// that promises more than it holds is refused here, naming the first element that is
// missing or short. Headers this cannot parse are left to assimp.
void check_ascii_ply(const std::string& path, const std::string& text) {
    struct Property {
        bool list = false;
    };
    struct Element {
        std::string name;
        unsigned long long count = 0;
        std::vector<Property> properties;
    };
    std::vector<Element> elements;
    std::size_t pos = 0, line_number = 0;
    auto next_line = [&](std::string& line) {
        if (pos >= text.size()) return false;
        std::size_t eol = text.find('\n', pos);
        if (eol == std::string::npos) eol = text.size();
        line = text.substr(pos, eol - pos);
        if (!line.empty() && line.back() == '\r') line.pop_back();
        pos = eol + 1;
        ++line_number;
        return true;
    };
    std::string line;
    bool ascii = false, header_done = false;
    if (!next_line(line) || line != "ply") return;
    while (next_line(line)) {
        std::istringstream words(line);
        std::string keyword;
        words >> keyword;
        if (keyword == "end_header") {
            header_done = true;
            break;
        }
        if (keyword == "format") {
            std::string format;
            words >> format;
            ascii = format == "ascii";
        } else if (keyword == "element") {
            Element e;
            if (!(words >> e.name >> e.count)) return;
            elements.push_back(e);
        } else if (keyword == "property") {
            if (elements.empty()) return;
            std::string type;
            words >> type;
            elements.back().properties.push_back({type == "list"});
        } else if (keyword != "comment" && keyword != "obj_info" && !keyword.empty()) {
            return;
        }
    }
    if (!header_done || !ascii) return;
    auto is_number = [](const std::string& token) {
        char* end = nullptr;
        std::strtod(token.c_str(), &end);
        return end != token.c_str() && *end == '\0';
    };
    for (const Element& e : elements) {
        for (unsigned long long i = 0; i < e.count; ++i) {
            const std::string where = e.name + " " + std::to_string(i) + " of " + std::to_string(e.count);
            if (!next_line(line))
                malformed(path, "its header promises " + std::to_string(e.count) + " " + e.name +
                                    " elements, but the data ends before " + where);
            std::istringstream words(line);
            std::vector<std::string> tokens;
            for (std::string t; words >> t;) tokens.push_back(t);
            const std::string at_line = "line " + std::to_string(line_number) + " (" + where + ")";
            auto too_short = [&] {
                malformed(path, at_line + " holds " + std::to_string(tokens.size()) +
                                    " values, fewer than the header's properties need");
            };
            std::size_t next = 0;
            for (const Property& prop : e.properties) {
                unsigned long need = 1;
                if (prop.list) {
                    if (next >= tokens.size()) too_short();
                    char* end = nullptr;
                    need = std::strtoul(tokens[next].c_str(), &end, 10);
                    if (end == tokens[next].c_str() || *end != '\0' || tokens[next][0] == '-')
                        malformed(path, at_line + " has the list count '" + tokens[next] + "'");
                    ++next;
                }
                for (unsigned long k = 0; k < need; ++k, ++next) {
                    if (next >= tokens.size()) too_short();
                    if (!is_number(tokens[next]))
                        malformed(path, at_line + " holds '" + tokens[next] + "', not a number");
                }
            }
        }
    }
}

}  // namespace

// Some loaders reserve memory from counts in the file header before reading any data, so
// a corrupt header (assimp's own invalid/OutOfMemory.off) makes them allocate gigabytes and
// the kernel kill the process. Every element takes at least a byte of the file: a header
// promising more elements than the file has bytes is rejected up front.
void check_header_counts(const std::string& path, std::uintmax_t file_size) {
    const std::string ext = lower_extension(path);
    std::ifstream in(path, std::ios::binary);
    auto too_many = [&](unsigned long long count, const char* what) {
        if (count > file_size)
            malformed(path, "its header promises " + std::to_string(count) + " " + what + " in " +
                                std::to_string(file_size) + " bytes");
    };
    if (ext == ".off") {
        std::stringstream ss;
        ss << in.rdbuf();
        unsigned nv = 0, nf = 0;
        bool found = false;
        off_header_counts(ss.str(), nv, nf, found);
        if (found) {
            too_many(nv, "vertices");
            too_many(nf, "faces");
        }
    } else if (ext == ".ply") {
        // The header (a binary file's data is not needed); all of an ASCII file.
        std::string text(std::size_t(std::min<std::uintmax_t>(file_size, 1 << 20)), '\0');
        in.read(text.data(), std::streamsize(text.size()));
        text.resize(std::size_t(in.gcount()));
        const std::size_t header_end = text.find("end_header");
        if (text.substr(0, header_end).find("format ascii") != std::string::npos && file_size > text.size()) {
            std::stringstream rest;
            rest << in.rdbuf();
            text += rest.str();
        }
        std::istringstream lines(text);
        std::string line;
        while (std::getline(lines, line) && line.rfind("end_header", 0) != 0) {
            std::istringstream words(line);
            std::string keyword, name;
            unsigned long long count = 0;
            if (words >> keyword >> name >> count && keyword == "element") too_many(count, "elements");
        }
        check_ascii_ply(path, text);
    } else if (ext == ".stl") {
        char header[84] = {};
        in.read(header, 84);
        if (in.gcount() == 84 && std::string(header, 5) != "solid") {
            std::uint32_t n;
            std::memcpy(&n, header + 80, 4);
            if (84ull + 50ull * n > file_size)
                throw Error("mesh file '" + path + "' is malformed: binary STL promises " +
                            std::to_string(n) + " triangles in " + std::to_string(file_size) + " bytes");
        }
    }
}

}  // namespace simffd::app
