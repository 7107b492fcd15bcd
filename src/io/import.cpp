// Mesh import (include/vclay/import.h, docs/import.md): a mesh file → checked triangles
// (assimp) → clay (OpenVDB's mesh-to-volume conversion, the density from the signed distance).
//
// Inside and outside. A closed mesh (every edge shared by two or more triangles) takes the
// sign OpenVDB's conversion computes (a flood fill from outside the narrow band: robust to
// self-intersections, overlapping shells and inconsistent orientation). An open mesh lets
// that flood fill leak through its holes, so there a cell is also inside when at least 4 of
// the 6 axis rays from its centre (±x, ±y, ±z) cross the surface an odd number of times
// or OpenVDB finds it inside beyond the narrow band (Nooruddin & Turk 2003, "Simplification and repair of polygonal models using volumetric
// techniques"): a box without its bottom still fills, since 5 of the 6 rays see a wall.
#include "vclay/import.h"

#include <algorithm>
#include <atomic>
#include <cerrno>
#include <cmath>
#include <cstdint>
#include <cstring>
#include <deque>
#include <filesystem>
#include <fstream>
#include <limits>
#include <mutex>
#include <optional>
#include <sstream>
#include <unordered_map>
#include <assimp/Importer.hpp>
#include <assimp/config.h>
#include <assimp/postprocess.h>
#include <assimp/scene.h>
#include <glm/geometric.hpp>
#include <nlohmann/json.hpp>
#include <openvdb/openvdb.h>
#include <openvdb/tools/MeshToVolume.h>

#include "core/stencil.h"

namespace vclay {

double ImportedMesh::longest_side() const {
  const glm::dvec3 e = hi - lo;
  return std::max({e.x, e.y, e.z});
}

namespace {

constexpr double kMaxPlacedCells = 1024; // cells a placed mesh may span on an axis (voxelising cost)
constexpr float kBand = 3.0f;            // narrow band each side of the surface (cells)

std::string num(double x) {
  std::ostringstream s;
  s.precision(6);
  s << x;
  return s.str();
}

// ---- declared sizes of binary files, checked before a parser trusts them ----

std::string lower_extension(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  return ext;
}

// Binary STL: 80-byte header, uint32 triangle count, 50 bytes per triangle. A file that is not
// exactly that size must be ASCII ("solid …").
std::string check_stl(const std::string& bytes_head, std::uintmax_t size) {
  if (size >= 84) {
    std::uint32_t count;
    std::memcpy(&count, bytes_head.data() + 80, 4);
    if (84 + 50 * std::uintmax_t(count) == size) return "";
    std::size_t at = bytes_head.find_first_not_of(" \t\r\n");
    if (at != std::string::npos && bytes_head.compare(at, 5, "solid") == 0) return "";
    return "truncated or corrupt binary STL: the header declares " + std::to_string(count) + " triangles (" +
           std::to_string(84 + 50 * std::uintmax_t(count)) + " bytes) but the file has " + std::to_string(size) + " bytes";
  }
  std::size_t at = bytes_head.find_first_not_of(" \t\r\n");
  if (at != std::string::npos && bytes_head.compare(at, 5, "solid") == 0) return "";
  return "truncated binary STL: " + std::to_string(size) + " bytes, less than the 84-byte header";
}

// glTF 2.0 (.gltf JSON, .glb container): the container's lengths against the file, and the
// sizes the JSON declares (buffers, buffer views, accessors) against the bytes that back them,
// before assimp allocates what they declare (a GLB whose chunk claimed 4 GB, found by fuzz_mesh).
std::string check_gltf(const std::string& path, std::uintmax_t size, bool binary) {
  std::ifstream file(path, std::ios::binary);
  auto read = [&](std::uintmax_t at, std::uintmax_t n) {
    std::string b(std::size_t(n), '\0');
    file.seekg(std::streamoff(at));
    file.read(b.data(), std::streamsize(n));
    return b;
  };
  auto u32 = [](const std::string& b, std::size_t at) {
    std::uint32_t v;
    std::memcpy(&v, b.data() + at, 4);
    return v;
  };
  std::string text;
  std::uintmax_t bin = 0;  // bytes of the GLB's binary chunk
  if (binary) {
    if (size < 20) return "truncated GLB: " + std::to_string(size) + " bytes, less than the 20-byte header and chunk header";
    const std::string head = read(0, 20);
    if (head.compare(0, 4, "glTF") != 0) return "not a GLB file: expected the magic 'glTF' at byte 0";
    if (u32(head, 4) != 2) return "GLB version " + std::to_string(u32(head, 4)) + " (expected 2)";
    if (u32(head, 8) != size)
      return "truncated or corrupt GLB: the header declares " + std::to_string(u32(head, 8)) + " bytes but the file has " + std::to_string(size);
    const std::uintmax_t json = u32(head, 12);
    if (head.compare(16, 4, "JSON") != 0) return "GLB: the first chunk is not JSON (byte 16)";
    if (20 + json > size)
      return "truncated GLB: the JSON chunk declares " + std::to_string(json) + " bytes, the file has " + std::to_string(size - 20) + " after its header";
    text = read(20, json);
    const std::uintmax_t next = 20 + json;
    if (next + 8 <= size) {
      const std::string chunk = read(next, 8);
      bin = u32(chunk, 0);
      if (next + 8 + bin > size)
        return "truncated GLB: the chunk at byte " + std::to_string(next) + " declares " + std::to_string(bin) + " bytes, the file has " +
               std::to_string(size - next - 8) + " after it";
      if (chunk.compare(4, 4, std::string("BIN\0", 4)) != 0) bin = 0;
    }
  } else {
    text = read(0, size);
  }
  if (!file) return std::string("cannot read: ") + std::strerror(errno);
  const nlohmann::json j = nlohmann::json::parse(text, nullptr, false);
  if (j.is_discarded() || !j.is_object()) return "glTF: the JSON does not parse as an object";
  // a non-negative integer member, `fallback` when absent, kBad when not such a number
  constexpr std::uintmax_t kBad = ~std::uintmax_t(0);
  auto count = [](const nlohmann::json& o, const char* key, std::uintmax_t fallback) -> std::uintmax_t {
    if (!o.is_object()) return kBad;
    if (!o.contains(key)) return fallback;
    const nlohmann::json& v = o[key];
    if (!v.is_number_unsigned() && !(v.is_number_integer() && v.get<std::int64_t>() >= 0)) return kBad;
    return v.get<std::uintmax_t>();
  };
  auto list = [&](const char* key) { return j.contains(key) && j[key].is_array() ? j[key] : nlohmann::json::array(); };
  const nlohmann::json buffers = list("buffers"), views = list("bufferViews"), accessors = list("accessors");
  std::vector<std::uintmax_t> buffer_bytes;
  for (std::size_t i = 0; i < buffers.size(); ++i) {
    const std::string what = "glTF buffer " + std::to_string(i);
    const nlohmann::json& b = buffers[i];
    const std::uintmax_t bytes = count(b, "byteLength", kBad);
    if (bytes == kBad) return what + ": expected an object with a non-negative byteLength";
    std::uintmax_t have = 0;
    if (!b.contains("uri")) {
      have = i == 0 ? bin : 0;
    } else if (!b["uri"].is_string()) {
      return what + ": uri is not a string";
    } else if (const std::string uri = b["uri"]; uri.rfind("data:", 0) == 0) {
      const std::size_t comma = uri.find(',');
      have = comma == std::string::npos ? 0 : (uri.size() - comma - 1) / 4 * 3 + 2;
    } else {
      std::error_code ec;
      const std::filesystem::path ext = std::filesystem::path(path).parent_path() / uri;
      have = std::filesystem::is_regular_file(ext, ec) ? std::filesystem::file_size(ext, ec) : 0;
      if (ec) have = 0;
    }
    if (bytes > have)
      return what + " declares " + std::to_string(bytes) + " bytes but its data holds " + std::to_string(have);
    buffer_bytes.push_back(bytes);
  }
  std::vector<std::uintmax_t> view_bytes, view_stride;
  for (std::size_t i = 0; i < views.size(); ++i) {
    const std::string what = "glTF bufferView " + std::to_string(i);
    const nlohmann::json& v = views[i];
    const std::uintmax_t buffer = count(v, "buffer", kBad), offset = count(v, "byteOffset", 0), bytes = count(v, "byteLength", kBad),
                         stride = count(v, "byteStride", 0);
    if (buffer >= buffer_bytes.size() || offset == kBad || bytes == kBad || stride == kBad)
      return what + ": expected a buffer index below " + std::to_string(buffer_bytes.size()) + " and non-negative byteOffset, byteLength";
    if (offset > buffer_bytes[buffer] || bytes > buffer_bytes[buffer] - offset)
      return what + ": bytes " + std::to_string(offset) + " + " + std::to_string(bytes) + " beyond its buffer's " +
             std::to_string(buffer_bytes[buffer]);
    view_bytes.push_back(bytes);
    view_stride.push_back(stride);
  }
  for (std::size_t i = 0; i < accessors.size(); ++i) {
    const std::string what = "glTF accessor " + std::to_string(i);
    const nlohmann::json& a = accessors[i];
    if (!a.is_object() || !a.contains("type") || !a["type"].is_string()) return what + ": expected an object with a type";
    const std::string type = a["type"];
    const int components = type == "SCALAR" ? 1 : type == "VEC2" ? 2 : type == "VEC3" ? 3 : type == "VEC4" ? 4 : type == "MAT2" ? 4
                           : type == "MAT3" ? 9 : type == "MAT4" ? 16 : 0;
    const std::uintmax_t kind = count(a, "componentType", 0);
    const int bytes = kind == 5120 || kind == 5121 ? 1 : kind == 5122 || kind == 5123 ? 2 : kind == 5125 || kind == 5126 ? 4 : 0;
    const std::uintmax_t n = count(a, "count", kBad), offset = count(a, "byteOffset", 0);
    if (components == 0 || bytes == 0 || n == kBad || offset == kBad)
      return what + ": expected a known type and componentType and a non-negative count";
    const std::uintmax_t element = std::uintmax_t(components) * std::uintmax_t(bytes);
    if (n > (std::uintmax_t(1) << 32) / element) return what + ": " + std::to_string(n) + " elements (too many)";
    if (!a.contains("bufferView")) {
      if (n * element > (std::uintmax_t(256) << 20)) return what + ": " + std::to_string(n) + " elements without data (at most 256 MiB)";
      continue;
    }
    const std::uintmax_t view = count(a, "bufferView", kBad);
    if (view >= view_bytes.size()) return what + ": bufferView index beyond the " + std::to_string(view_bytes.size()) + " views";
    const std::uintmax_t stride = view_stride[view] ? view_stride[view] : element;
    if (offset > view_bytes[view] || (n > 0 && stride > view_bytes[view]))
      return what + ": byteOffset " + std::to_string(offset) + " or stride " + std::to_string(stride) + " beyond its bufferView's " +
             std::to_string(view_bytes[view]) + " bytes";
    const std::uintmax_t need = n == 0 ? 0 : offset + (n - 1) * stride + element;
    if (need > view_bytes[view])
      return what + ": " + std::to_string(n) + " elements need " + std::to_string(need) + " bytes, its bufferView has " +
             std::to_string(view_bytes[view]);
  }
  return "";
}

// PLY: the header's element counts against the bytes that follow it (each element needs at
// least its fixed-size properties in binary, or two characters in ASCII).
std::string check_ply(const std::string& path, std::uintmax_t size) {
  // the header lies within the first MiB (bounded memory whatever the file holds)
  std::ifstream file(path, std::ios::binary);
  std::string head(std::size_t(std::min<std::uintmax_t>(size, 1 << 20)), '\0');
  file.read(head.data(), std::streamsize(head.size()));
  std::istringstream in(head);
  std::string line, format;
  std::uintmax_t header = 0, least = 0;
  std::uintmax_t count = 0, element_bytes = 0;
  bool have_element = false;
  auto type_size = [](const std::string& t) -> int {
    if (t == "char" || t == "uchar" || t == "int8" || t == "uint8") return 1;
    if (t == "short" || t == "ushort" || t == "int16" || t == "uint16") return 2;
    if (t == "int" || t == "uint" || t == "float" || t == "int32" || t == "uint32" || t == "float32") return 4;
    if (t == "double" || t == "float64") return 8;
    return 0;
  };
  auto close_element = [&] {
    if (have_element) least += count * (format == "ascii" ? 2 : std::max<std::uintmax_t>(element_bytes, 1));
  };
  for (int lines = 0; std::getline(in, line); ++lines) {
    header += line.size() + 1;
    if (!line.empty() && line.back() == '\r') line.pop_back();
    if (lines > 10000 || header > 1 << 20) return "PLY header too long (no end_header)";
    std::istringstream words(line);
    std::string word;
    words >> word;
    if (lines == 0) {
      if (word != "ply") return "not a PLY file (no 'ply' on the first line)";
      continue;
    }
    const std::string at = "PLY header line " + std::to_string(lines + 1) + ": ";
    // only the keywords of the format: whatever else is there is refused before the reader
    // (assimp) sees it, so that a mangled header cannot make it allocate without bound
    if (word != "format" && word != "comment" && word != "obj_info" && word != "element" && word != "property" &&
        word != "end_header")
      return at + "expected format, comment, obj_info, element, property or end_header";
    if (word == "format") {
      std::string version;
      words >> format >> version;
      if (format != "ascii" && format != "binary_little_endian" && format != "binary_big_endian")
        return at + "expected the format ascii, binary_little_endian or binary_big_endian";
      if (version != "1.0") return at + "expected format version 1.0";
    }
    if (word == "element") {
      close_element();
      std::string name, n;
      words >> name >> n;
      if (n.empty() || n.find_first_not_of("0123456789") != std::string::npos || n.size() > 18)
        return "PLY header: element '" + name + "' has a bad count '" + n + "'";
      count = std::stoull(n);
      element_bytes = 0;
      have_element = true;
    }
    if (word == "property") {
      if (!have_element) return at + "a property before any element";
      std::string type, name;
      words >> type;
      if (type == "list") {
        std::string count_type, item_type;
        words >> count_type >> item_type >> name;
        if (type_size(count_type) == 0 || type_size(item_type) == 0 || name.empty())
          return at + "expected 'property list COUNT_TYPE ITEM_TYPE NAME' with known types";
        element_bytes += std::uintmax_t(type_size(count_type));
      } else {
        words >> name;
        if (type_size(type) == 0 || name.empty()) return at + "expected 'property TYPE NAME' with a known type";
        element_bytes += std::uintmax_t(type_size(type));
      }
    }
    if (word == "end_header") {
      if (format.empty()) return at + "end_header before the format line";
      close_element();
      if (least > size - std::min(size, header))
        return "truncated PLY: the header declares elements needing at least " + std::to_string(least) +
               " bytes after it, the file has " + std::to_string(size - std::min(size, header));
      return "";
    }
  }
  return "truncated PLY: no end_header in the file's first MiB";
}

// ---- reading ----

struct PositionKey {
  std::uint32_t x, y, z;
  bool operator==(const PositionKey&) const = default;
};
struct PositionHash {
  std::size_t operator()(const PositionKey& k) const {
    std::uint64_t h = k.x * 0x9E3779B97F4A7C15ull;
    h ^= (k.y + 0x632BE59BD9B4E019ull + (h << 6) + (h >> 2));
    h ^= (k.z + 0x85157AF5ull + (h << 6) + (h >> 2));
    return std::size_t(h);
  }
};
std::uint32_t float_bits(float v) {
  if (v == 0.0f) v = 0.0f;  // −0 and +0 are one position
  std::uint32_t b;
  std::memcpy(&b, &v, 4);
  return b;
}

std::size_t count_boundary_edges(const std::vector<glm::uvec3>& triangles) {
  std::unordered_map<std::uint64_t, std::uint32_t> uses;
  uses.reserve(triangles.size() * 2);
  for (const glm::uvec3& t : triangles)
    for (int e = 0; e < 3; ++e) {
      std::uint32_t a = t[e], b = t[(e + 1) % 3];
      if (a > b) std::swap(a, b);
      ++uses[(std::uint64_t(a) << 32) | b];
    }
  std::size_t boundary = 0;
  for (const auto& [edge, n] : uses) boundary += n == 1;
  return boundary;
}

}  // namespace

Result<ImportedMesh> read_mesh(const std::string& path) {
  std::error_code ec;
  if (!std::filesystem::exists(path, ec)) return InputError{path, "", "no such file"};
  if (!std::filesystem::is_regular_file(path, ec)) return InputError{path, "", "not a regular file"};
  const std::uintmax_t size = std::filesystem::file_size(path, ec);
  if (ec) return InputError{path, "", "cannot read: " + ec.message()};
  if (size == 0) return InputError{path, "", "empty file"};
  if (size > kMaxMeshFileBytes) return InputError{path, "", "file too large: " + std::to_string(size) + " bytes (at most 1 GiB)"};

  const std::string ext = lower_extension(path);
  if (ext == ".glb" || ext == ".gltf") {
    std::string problem = check_gltf(path, size, ext == ".glb");
    if (!problem.empty()) return InputError{path, "", problem};
  }
  if (ext == ".stl" || ext == ".ply") {
    std::ifstream in(path, std::ios::binary);
    std::string head(std::size_t(std::min<std::uintmax_t>(size, 84)), '\0');
    in.read(head.data(), std::streamsize(head.size()));
    if (!in) return InputError{path, "", std::string("cannot read: ") + std::strerror(errno)};
    std::string problem = ext == ".stl" ? check_stl(head, size) : check_ply(path, size);
    if (!problem.empty()) return InputError{path, "", problem};
  }

  Assimp::Importer importer;
  importer.SetPropertyInteger(AI_CONFIG_PP_SBP_REMOVE, aiPrimitiveType_POINT | aiPrimitiveType_LINE);
  const aiScene* scene = nullptr;
  try {
    scene = importer.ReadFile(path, aiProcess_ValidateDataStructure);
    if (scene) {
      // assimp's post-processing asserts (abort) on faces that disagree with a mesh's primitive
      // types, which some loaders derive from the header rather than the faces (a PLY found by
      // fuzz_mesh): the faces are checked, and the types recomputed from them, before it runs
      for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
        aiMesh& mesh = *scene->mMeshes[mi];
        unsigned types = 0;
        for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
          const aiFace& face = mesh.mFaces[f];
          if (face.mNumIndices == 0 || !face.mIndices)
            return InputError{path, "", "mesh " + std::to_string(mi) + ", face " + std::to_string(f) + ": no vertices (expected at least 1)"};
          for (unsigned k = 0; k < face.mNumIndices; ++k)
            if (face.mIndices[k] >= mesh.mNumVertices)
              return InputError{path, "", "mesh " + std::to_string(mi) + ", face " + std::to_string(f) + ": vertex index " +
                                              std::to_string(face.mIndices[k]) + " out of range (" + std::to_string(mesh.mNumVertices) +
                                              " vertices)"};
          types |= face.mNumIndices == 1   ? aiPrimitiveType_POINT
                   : face.mNumIndices == 2 ? aiPrimitiveType_LINE
                   : face.mNumIndices == 3 ? aiPrimitiveType_TRIANGLE
                                           : aiPrimitiveType_POLYGON;
        }
        mesh.mPrimitiveTypes = types;
      }
      scene = importer.ApplyPostProcessing(aiProcess_Triangulate | aiProcess_PreTransformVertices | aiProcess_SortByPType);
    }
  } catch (const std::exception& e) {
    return InputError{path, "", std::string("cannot read as a mesh: ") + e.what()};
  }
  if (!scene) return InputError{path, "", std::string("cannot read as a mesh: ") + importer.GetErrorString()};

  ImportedMesh m;
  m.path = path;
  bool any_colour = false;
  for (unsigned i = 0; i < scene->mNumMeshes; ++i) any_colour |= scene->mMeshes[i]->HasVertexColors(0);
  std::unordered_map<PositionKey, std::uint32_t, PositionHash> welded;
  std::size_t faces = 0;
  for (unsigned mi = 0; mi < scene->mNumMeshes; ++mi) {
    const aiMesh& mesh = *scene->mMeshes[mi];
    const std::string which = scene->mNumMeshes > 1 ? "mesh " + std::to_string(mi) + ", " : "";
    std::vector<std::uint32_t> remap(mesh.mNumVertices);
    for (unsigned v = 0; v < mesh.mNumVertices; ++v) {
      const aiVector3D& p = mesh.mVertices[v];
      for (int a = 0; a < 3; ++a)
        if (!std::isfinite(p[a]) || std::abs(p[a]) > kMaxMeshCoordinate)
          return InputError{path, "", which + (std::isfinite(p[a]) ? "a vertex has an absurd coordinate " + num(p[a]) + " (magnitude at most 1e15)"
                                                                   : "a vertex has a non-finite coordinate (" + num(p[a]) + ")")};
      glm::vec3 colour(kClayColour[0], kClayColour[1], kClayColour[2]);
      if (mesh.HasVertexColors(0)) {
        const aiColor4D& c = mesh.mColors[0][v];
        if (!std::isfinite(c.r) || !std::isfinite(c.g) || !std::isfinite(c.b))
          return InputError{path, "", which + "a vertex has a non-finite colour"};
        colour = glm::clamp(glm::vec3(c.r, c.g, c.b), 0.0f, 1.0f);
      }
      auto [it, fresh] = welded.emplace(PositionKey{float_bits(p.x), float_bits(p.y), float_bits(p.z)}, std::uint32_t(m.positions.size()));
      if (fresh) {
        m.positions.emplace_back(p.x, p.y, p.z);
        if (any_colour) m.colours.push_back(colour);
      }
      remap[v] = it->second;
    }
    for (unsigned f = 0; f < mesh.mNumFaces; ++f) {
      const aiFace& face = mesh.mFaces[f];
      if (face.mNumIndices != 3) continue;  // points and lines
      ++faces;
      glm::uvec3 t;
      for (int k = 0; k < 3; ++k) {
        if (face.mIndices[k] >= mesh.mNumVertices)
          return InputError{path, "", which + "face " + std::to_string(f) + ": vertex index " + std::to_string(face.mIndices[k]) +
                                          " out of range (" + std::to_string(mesh.mNumVertices) + " vertices)"};
        t[k] = remap[face.mIndices[k]];
      }
      if (t[0] == t[1] || t[1] == t[2] || t[2] == t[0]) continue;  // degenerate: encloses nothing
      m.triangles.push_back(t);
      if (m.triangles.size() > kMaxMeshTriangles)
        return InputError{path, "", "too many triangles (at most " + std::to_string(kMaxMeshTriangles) + ")"};
    }
  }
  if (m.triangles.empty())
    return InputError{path, "", faces == 0 ? "no triangles in the file" : "every triangle is degenerate (two corners at one position)"};
  // only the vertices triangles use count for the bounding box
  std::vector<bool> used(m.positions.size(), false);
  for (const glm::uvec3& t : m.triangles) used[t.x] = used[t.y] = used[t.z] = true;
  m.lo = glm::dvec3(std::numeric_limits<double>::max());
  m.hi = glm::dvec3(std::numeric_limits<double>::lowest());
  for (std::size_t v = 0; v < m.positions.size(); ++v)
    if (used[v]) {
      m.lo = glm::min(m.lo, glm::dvec3(m.positions[v]));
      m.hi = glm::max(m.hi, glm::dvec3(m.positions[v]));
    }
  m.boundary_edges = count_boundary_edges(m.triangles);
  return m;
}

Result<FittedGrid> fit_grid(const ImportedMesh& mesh, const ImportFit& fit) {
  auto error = [&](const std::string& where, const std::string& message) { return InputError{mesh.path, where, message}; };
  if (fit.grid && fit.size) return error("--grid", "--grid and --size cannot be combined (--grid sets the scale itself)");
  if (fit.grid && fit.cell) return error("--grid", "--grid and --cell cannot be combined (--grid uses cells of edge 1)");
  if (!fit.grid && !fit.cell && !fit.size) return error("", "one of --grid, --cell or --size is required");
  const double longest = mesh.longest_side();
  if (!(longest > 0.0)) return error("", "the mesh's bounding box has no extent (all its vertices at one point)");

  FittedGrid f;
  double h = 1.0, scale = 1.0;
  if (fit.grid) {
    if (*fit.grid < 2 * kImportMargin + 1 || *fit.grid > kMaxGridAxis)
      return error("--grid", "expected a grid of " + std::to_string(2 * kImportMargin + 1) + " to " + std::to_string(kMaxGridAxis) +
                                 " cells, got " + std::to_string(*fit.grid));
    scale = double(*fit.grid - 2 * kImportMargin) / longest;
  }
  if (fit.cell) {
    if (!(std::isfinite(*fit.cell) && *fit.cell > 0.0)) return error("--cell", "expected a positive cell size, got " + num(*fit.cell));
    h = *fit.cell;
  }
  if (fit.size) {
    if (!(std::isfinite(*fit.size) && *fit.size > 0.0)) return error("--size", "expected a positive size, got " + num(*fit.size));
    scale = *fit.size / longest;
  }
  glm::dvec3 cells;
  for (int a = 0; a < 3; ++a) {
    const double span = (mesh.hi[a] - mesh.lo[a]) * scale / h;  // cells the mesh spans
    cells[a] = std::ceil(span * (1.0 - 1e-12)) + 2 * kImportMargin;  // exact spans stay exact
    cells[a] = std::max(cells[a], double(2 * kImportMargin + 1));
  }
  if (cells.x > kMaxGridAxis || cells.y > kMaxGridAxis || cells.z > kMaxGridAxis) {
    const double bytes = cells.x * cells.y * cells.z * 20.0;  // density + 4 property floats per cell
    const std::string option = fit.cell ? "--cell" : fit.size ? "--size" : "--grid";
    return error(option, "the grid would be " + num(cells.x) + "×" + num(cells.y) + "×" + num(cells.z) + " cells (about " +
                             num(bytes / double(1 << 30)) + " GiB): at most " + std::to_string(kMaxGridAxis) +
                             " cells per axis, to bound memory (use a larger --cell or a smaller --size)");
  }
  f.grid.size = glm::ivec3(cells);
  f.grid.cell = h;
  f.placement.scale = scale;
  f.placement.centre = glm::dvec3(f.grid.size) * h / 2.0;
  return f;
}

namespace {

// The mesh in OpenVDB's index space (cell (i,j,k) centred at integer (i,j,k)), in doubles.
struct IndexSpaceMesh {
  const std::vector<glm::dvec3>& points;
  const std::vector<glm::uvec3>& triangles;
  std::size_t polygonCount() const { return triangles.size(); }
  std::size_t pointCount() const { return points.size(); }
  std::size_t vertexCount(std::size_t) const { return 3; }
  void getIndexSpacePoint(std::size_t n, std::size_t v, openvdb::Vec3d& pos) const {
    const glm::dvec3& p = points[triangles[n][int(v)]];
    pos = openvdb::Vec3d(p.x, p.y, p.z);
  }
};

// Per cell, how many of the 6 axis rays from its centre cross the surface an odd number of
// times. The rays are offset by a tiny irrational amount so they miss edges and vertices.
std::vector<std::uint8_t> ray_votes(const std::vector<glm::dvec3>& p, const std::vector<glm::uvec3>& tris, const GridSpec& g) {
  std::vector<std::uint8_t> votes(g.cells(), 0);
  const double offset[3] = {1.2345e-5 * std::sqrt(2.0), 2.3456e-5 * std::sqrt(3.0), 3.4567e-5 * std::sqrt(5.0)};
  for (int a = 0; a < 3; ++a) {
    const int b = (a + 1) % 3, c = (a + 2) % 3;
    const int nb = g.size[b], nc = g.size[c];
    std::vector<std::vector<double>> hits(std::size_t(nb) * nc);
    for (const glm::uvec3& t : tris) {
      const glm::dvec3 &p0 = p[t.x], &p1 = p[t.y], &p2 = p[t.z];
      const double area = (p1[b] - p0[b]) * (p2[c] - p0[c]) - (p1[c] - p0[c]) * (p2[b] - p0[b]);
      if (area == 0.0) continue;  // parallel to the rays
      const double ob = offset[b], oc = offset[c];
      const int b0 = std::max(0, int(std::ceil(std::min({p0[b], p1[b], p2[b]}) - ob)));
      const int b1 = std::min(nb - 1, int(std::floor(std::max({p0[b], p1[b], p2[b]}) - ob)));
      const int c0 = std::max(0, int(std::ceil(std::min({p0[c], p1[c], p2[c]}) - oc)));
      const int c1 = std::min(nc - 1, int(std::floor(std::max({p0[c], p1[c], p2[c]}) - oc)));
      for (int jc = c0; jc <= c1; ++jc)
        for (int jb = b0; jb <= b1; ++jb) {
          const double qb = jb + ob, qc = jc + oc;
          const double w0 = ((p1[b] - qb) * (p2[c] - qc) - (p1[c] - qc) * (p2[b] - qb)) / area;
          const double w1 = ((p2[b] - qb) * (p0[c] - qc) - (p2[c] - qc) * (p0[b] - qb)) / area;
          const double w2 = 1.0 - w0 - w1;
          if (w0 < 0.0 || w1 < 0.0 || w2 < 0.0) continue;
          hits[std::size_t(jc) * nb + jb].push_back(w0 * p0[a] + w1 * p1[a] + w2 * p2[a]);
        }
    }
    for (int jc = 0; jc < nc; ++jc)
      for (int jb = 0; jb < nb; ++jb) {
        std::vector<double>& h = hits[std::size_t(jc) * nb + jb];
        std::sort(h.begin(), h.end());
        std::size_t below = 0;
        for (int ia = 0; ia < g.size[a]; ++ia) {
          while (below < h.size() && h[below] < ia) ++below;
          glm::ivec3 cell;
          cell[a] = ia, cell[b] = jb, cell[c] = jc;
          votes[g.index(cell.x, cell.y, cell.z)] += std::uint8_t((below & 1) + ((h.size() - below) & 1));
        }
      }
  }
  return votes;
}

// Barycentric coordinates of the point of triangle (a, b, c) closest to q (Ericson,
// Real-Time Collision Detection, 5.1.5).
glm::dvec3 closest_barycentric(const glm::dvec3& q, const glm::dvec3& a, const glm::dvec3& b, const glm::dvec3& c) {
  const glm::dvec3 ab = b - a, ac = c - a, ap = q - a;
  const double d1 = glm::dot(ab, ap), d2 = glm::dot(ac, ap);
  if (d1 <= 0 && d2 <= 0) return {1, 0, 0};
  const glm::dvec3 bp = q - b;
  const double d3 = glm::dot(ab, bp), d4 = glm::dot(ac, bp);
  if (d3 >= 0 && d4 <= d3) return {0, 1, 0};
  const double vc = d1 * d4 - d3 * d2;
  if (vc <= 0 && d1 >= 0 && d3 <= 0) {
    const double v = d1 / (d1 - d3);
    return {1 - v, v, 0};
  }
  const glm::dvec3 cp = q - c;
  const double d5 = glm::dot(ab, cp), d6 = glm::dot(ac, cp);
  if (d6 >= 0 && d5 <= d6) return {0, 0, 1};
  const double vb = d5 * d2 - d1 * d6;
  if (vb <= 0 && d2 >= 0 && d6 <= 0) {
    const double w = d2 / (d2 - d6);
    return {1 - w, 0, w};
  }
  const double va = d3 * d6 - d5 * d4;
  if (va <= 0 && (d4 - d3) >= 0 && (d5 - d6) >= 0) {
    const double w = (d4 - d3) / ((d4 - d3) + (d5 - d6));
    return {0, 1 - w, w};
  }
  const double denom = va + vb + vc;
  if (!(denom > 0)) return {1.0 / 3, 1.0 / 3, 1.0 / 3};  // degenerate triangle
  const double v = vb / denom, w = vc / denom;
  return {1 - v - w, v, w};
}

void initialize_openvdb() {
  static std::once_flag once;
  std::call_once(once, [] { openvdb::initialize(); });
}

// ImportProgress behind OpenVDB's interrupter (whose percentages map to [0, share]) and the
// later passes: one call at a time, fractions never decreasing, a cancel remembered.
class Reporter : public openvdb::util::NullInterrupter {
 public:
  Reporter(const ImportProgress& progress, double share) : progress_(progress), share_(share) {}
  bool wasInterrupted(int percent = -1) override { return at(percent >= 0 ? share_ * std::min(percent, 100) / 100.0 : -1.0); }
  // fraction done (< 0: unchanged); true once cancelled
  bool at(double fraction) {
    if (cancelled_.load(std::memory_order_relaxed)) return true;
    if (!progress_) return false;
    // OpenVDB's worker threads ask without a percentage, often: whoever finds the lock taken
    // goes on
    std::unique_lock<std::mutex> lock(mutex_, std::defer_lock);
    if (fraction < 0.0) {
      if (!lock.try_lock()) return false;
    } else {
      lock.lock();
    }
    last_ = std::max(last_, std::min(fraction, 1.0));
    if (progress_(last_)) cancelled_ = true;
    return cancelled_;
  }
  bool cancelled() const { return cancelled_; }

 private:
  const ImportProgress& progress_;
  const double share_;
  std::mutex mutex_;
  double last_ = 0.0;
  std::atomic<bool> cancelled_{false};
};

}  // namespace

Result<State> mesh_to_clay(const ImportedMesh& mesh, const GridSpec& g, const Placement& placement,
                           const std::vector<Channel>& extra_channels, ClayReport* report, const ImportProgress& progress) {
  initialize_openvdb();
  // shares of the work: OpenVDB's signed distance 60 %, the ray votes of an open mesh 15 %,
  // the density 15 %, the colours 10 %
  Reporter reporter(progress, 0.6);
  const InputError cancelled{mesh.path, "", "cancelled"};
  if (reporter.at(0.0)) return cancelled;
  const double h = g.cell;
  // placed in index space: world = scale·(p − centre of the box) + centre; index = world/h − ½
  const glm::dvec3 mesh_centre = (mesh.lo + mesh.hi) / 2.0;
  const glm::dvec3 span = (mesh.hi - mesh.lo) * placement.scale / h;
  for (int a = 0; a < 3; ++a)
    if (!(span[a] <= kMaxPlacedCells))
      return InputError{mesh.path, "", "the placed mesh spans " + num(span[a]) + " cells on axis " + "xyz"[a] +
                                           " (at most " + num(kMaxPlacedCells) + ", to bound the conversion's memory)"};
  std::vector<glm::dvec3> points(mesh.positions.size());
  for (std::size_t v = 0; v < points.size(); ++v)
    points[v] = ((glm::dvec3(mesh.positions[v]) - mesh_centre) * placement.scale + placement.centre) / h - 0.5;
  const glm::dvec3 lo = (mesh.lo - mesh_centre) * placement.scale / h + placement.centre / h - 0.5;
  const glm::dvec3 hi = lo + span;
  for (int a = 0; a < 3; ++a)
    if (hi[a] < -0.5 || lo[a] > g.size[a] - 0.5)
      return InputError{mesh.path, "", std::string("the placed mesh lies outside the grid on axis ") + "xyz"[a]};

  // signed distance (world units) within kBand cells of the surface, ±kBand·h beyond
  openvdb::math::Transform::Ptr transform = openvdb::math::Transform::createLinearTransform(h);
  transform->postTranslate(openvdb::Vec3d(0.5 * h));
  openvdb::Int32Grid::Ptr nearest = openvdb::Int32Grid::create(-1);
  const bool coloured = !mesh.colours.empty();
  openvdb::FloatGrid::Ptr sdf;
  try {
    sdf = openvdb::tools::meshToVolume<openvdb::FloatGrid>(reporter, IndexSpaceMesh{points, mesh.triangles}, *transform, kBand,
                                                           kBand, 0, coloured ? nearest.get() : nullptr);
  } catch (const std::exception& e) {
    return InputError{mesh.path, "", std::string("mesh-to-volume conversion failed: ") + e.what()};
  }
  if (reporter.at(0.6)) return cancelled;
  const bool open = mesh.boundary_edges > 0;
  const std::vector<std::uint8_t> votes = open ? ray_votes(points, mesh.triangles, g) : std::vector<std::uint8_t>{};
  if (reporter.at(0.75)) return cancelled;

  // the signed distance of every cell; an open mesh's cells are inside by either test
  State s = make_state(g, extra_channels);
  std::vector<float> dist(g.cells());
  openvdb::FloatGrid::ConstAccessor acc = sdf->getConstAccessor();
  const double band = kBand * h;
  for (int k = 0; k < g.size.z; ++k)
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const std::size_t c = g.index(i, j, k);
        float d = std::clamp(acc.getValue(openvdb::Coord(i, j, k)), float(-band), float(band));
        // open: the vote, or OpenVDB's flood fill beyond the band (its sign near a sheet is not reliable)
        if (open) d = votes[c] >= 4 || d <= float(-band) ? -std::abs(d) : std::abs(d);
        dist[c] = d;
      }
  // ρ = clamp(½ − d/h, 0, 1): the fraction of the cell inside a locally flat surface. Outside
  // an open mesh, only cells beside an inside cell take part: a lone sheet has no inside.
  for (int k = 0; k < g.size.z; ++k) {
    if (reporter.at(0.75 + 0.15 * k / g.size.z)) return cancelled;
    for (int j = 0; j < g.size.y; ++j)
      for (int i = 0; i < g.size.x; ++i) {
        const std::size_t c = g.index(i, j, k);
        bool beside_inside = !open || dist[c] < 0.0f;
        for (int n = 0; n < 26 && !beside_inside; ++n) {
          const Neighbour& o = neighbours26()[n];
          beside_inside = g.inside(i + o.di, j + o.dj, k + o.dk) && dist[g.index(i + o.di, j + o.dj, k + o.dk)] < 0.0f;
        }
        // the conversion works in floats: within 1e-5 of empty or full is empty or full
        double rho = beside_inside ? std::clamp(0.5 - double(dist[c]) / h, 0.0, 1.0) : 0.0;
        if (rho < 1e-5) rho = 0.0;
        if (rho > 1.0 - 1e-5) rho = 1.0;
        s.density[c] = float(rho);
      }
  }
  if (reporter.at(0.9)) return cancelled;

  std::size_t from_mesh = 0;
  if (coloured) {
    // clay cells near the surface: the nearest triangle's vertex colours, interpolated
    std::vector<std::uint8_t> done(g.cells(), 0);
    std::deque<std::size_t> front;
    openvdb::Int32Grid::ConstAccessor near = nearest->getConstAccessor();
    for (int k = 0; k < g.size.z; ++k)
      for (int j = 0; j < g.size.y; ++j)
        for (int i = 0; i < g.size.x; ++i) {
          const std::size_t c = g.index(i, j, k);
          const int t = near.getValue(openvdb::Coord(i, j, k));
          if (s.density[c] <= 0.0f || t < 0 || std::size_t(t) >= mesh.triangles.size()) continue;
          const glm::uvec3& tri = mesh.triangles[std::size_t(t)];
          const glm::dvec3 w = closest_barycentric(glm::dvec3(i, j, k), points[tri.x], points[tri.y], points[tri.z]);
          const glm::dvec3 colour = w.x * glm::dvec3(mesh.colours[tri.x]) + w.y * glm::dvec3(mesh.colours[tri.y]) +
                                    w.z * glm::dvec3(mesh.colours[tri.z]);
          for (int a = 0; a < 3; ++a) s.props[kColour + a][c] = float(std::clamp(colour[a], 0.0, 1.0));
          done[c] = 1;
          front.push_back(c);
          ++from_mesh;
        }
    // deeper clay: the colour of the nearest coloured cell, breadth-first through the clay
    while (!front.empty()) {
      const std::size_t c = front.front();
      front.pop_front();
      const int i = int(c % g.size.x), j = int(c / g.size.x % g.size.y), k = int(c / (std::size_t(g.size.x) * g.size.y));
      const int step[6][3] = {{1, 0, 0}, {-1, 0, 0}, {0, 1, 0}, {0, -1, 0}, {0, 0, 1}, {0, 0, -1}};
      for (const auto& d : step) {
        if (!g.inside(i + d[0], j + d[1], k + d[2])) continue;
        const std::size_t n = g.index(i + d[0], j + d[1], k + d[2]);
        if (done[n] || s.density[n] <= 0.0f) continue;
        done[n] = 1;
        for (int a = 0; a < 3; ++a) s.props[kColour + a][n] = s.props[kColour + a][c];
        front.push_back(n);
      }
    }
  }
  if (reporter.at(1.0)) return cancelled;
  reset_accounting(s);
  if (!(s.initial_mass > 0.0))
    return InputError{mesh.path, "", std::string("the mesh gives no clay: it encloses no volume inside the grid") +
                                         (open ? " (it is open: " + std::to_string(mesh.boundary_edges) + " boundary edges)" : "")};
  if (report) {
    report->inside = open ? InsideTest::RayVote : InsideTest::FloodFill;
    report->coloured_cells = from_mesh;
  }
  return s;
}

}  // namespace vclay
