// Mesh files (mesh_export.h): PLY, OBJ, STL written by hand, glTF binary through tinygltf.
// Each is produced into a temporary file beside the target and renamed over it.
#include "vclay/mesh_export.h"

#include <algorithm>
#include <cctype>
#include <cerrno>
#include <charconv>
#include <cmath>
#include <cstdio>
#include <cstring>
#include <filesystem>
#include <fstream>
#include <functional>
#include <sstream>
#include <unistd.h>
#include <glm/geometric.hpp>
#include <tiny_gltf.h>

namespace vclay {

namespace {

// Writes a file through `fill` into PATH.tmp-PID, then renames it to PATH.
std::string atomic_write(const std::string& path, const std::function<bool(std::ostream&)>& fill) {
  const std::string tmp = path + ".tmp-" + std::to_string(::getpid());
  {
    std::ofstream out(tmp, std::ios::binary | std::ios::trunc);
    if (!out) return "cannot write " + path + ": " + std::strerror(errno);
    const bool ok = fill(out);
    out.flush();
    if (!ok || !out) {
      out.close();
      std::filesystem::remove(tmp);
      return "cannot write " + path + (ok ? ": write failed" : ": the mesh could not be encoded");
    }
  }
  if (std::rename(tmp.c_str(), path.c_str()) != 0) {
    const std::string error = std::strerror(errno);
    std::filesystem::remove(tmp);
    return "cannot write " + path + ": " + error;
  }
  return "";
}

template <class T>
void put(std::string& buf, const T& v) {
  buf.append(reinterpret_cast<const char*>(&v), sizeof v);
}

std::uint8_t to_byte(float c) { return std::uint8_t(std::lround(std::clamp(c, 0.0f, 1.0f) * 255.0f)); }

bool write_ply(const SurfaceMesh& m, std::ostream& out) {
  out << "ply\nformat binary_little_endian 1.0\ncomment vclay surface, world units\n"
      << "element vertex " << m.vertex_count() << "\n"
      << "property float x\nproperty float y\nproperty float z\n"
      << "property float nx\nproperty float ny\nproperty float nz\n"
      << "property uchar red\nproperty uchar green\nproperty uchar blue\n"
      << "element face " << m.triangle_count() << "\nproperty list uchar int vertex_indices\nend_header\n";
  std::string buf;
  buf.reserve(m.vertex_count() * 27 + m.triangle_count() * 13);
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    put(buf, m.positions[v]);
    put(buf, m.normals[v]);
    for (int c = 0; c < 3; ++c) put(buf, to_byte(m.colours[v][c]));
  }
  for (std::size_t f = 0; f < m.triangle_count(); ++f) {
    put(buf, std::uint8_t(3));
    for (int c = 0; c < 3; ++c) put(buf, std::int32_t(m.indices[3 * f + std::size_t(c)]));
  }
  out.write(buf.data(), std::streamsize(buf.size()));
  return true;
}

bool write_obj(const SurfaceMesh& m, std::ostream& out) {
  std::string buf = "# vclay surface, world units; v x y z r g b (colour in [0,1])\n";
  char num[32];
  auto add = [&](float x) {
    buf += ' ';
    auto r = std::to_chars(num, num + sizeof num, x);
    buf.append(num, r.ptr);
  };
  auto flush = [&] {
    out.write(buf.data(), std::streamsize(buf.size()));
    buf.clear();
  };
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    buf += 'v';
    for (int c = 0; c < 3; ++c) add(m.positions[v][c]);
    for (int c = 0; c < 3; ++c) add(m.colours[v][c]);
    buf += '\n';
    if (buf.size() > (1 << 20)) flush();
  }
  for (std::size_t v = 0; v < m.vertex_count(); ++v) {
    buf += "vn";
    for (int c = 0; c < 3; ++c) add(m.normals[v][c]);
    buf += '\n';
    if (buf.size() > (1 << 20)) flush();
  }
  for (std::size_t f = 0; f < m.triangle_count(); ++f) {
    buf += 'f';
    for (int c = 0; c < 3; ++c) {
      const std::string i = std::to_string(m.indices[3 * f + std::size_t(c)] + 1);
      buf += ' ' + i + "//" + i;
    }
    buf += '\n';
    if (buf.size() > (1 << 20)) flush();
  }
  flush();
  return true;
}

bool write_stl(const SurfaceMesh& m, std::ostream& out) {
  std::string buf(80, '\0');
  const char title[] = "vclay surface (binary STL, world units)";
  std::memcpy(buf.data(), title, sizeof title - 1);
  put(buf, std::uint32_t(m.triangle_count()));
  for (std::size_t f = 0; f < m.triangle_count(); ++f) {
    const glm::vec3 a = m.positions[m.indices[3 * f]], b = m.positions[m.indices[3 * f + 1]],
                    c = m.positions[m.indices[3 * f + 2]];
    glm::vec3 n = glm::cross(b - a, c - a);
    const float len = glm::length(n);
    n = len > 0.0f ? n / len : glm::vec3(0.0f);
    put(buf, n);
    put(buf, a);
    put(buf, b);
    put(buf, c);
    put(buf, std::uint16_t(0));
  }
  out.write(buf.data(), std::streamsize(buf.size()));
  return true;
}

bool write_glb(const SurfaceMesh& m, std::ostream& out) {
  tinygltf::Model model;
  model.asset.version = "2.0";
  model.asset.generator = "vclay";
  tinygltf::Buffer buffer;
  const std::size_t nv = m.vertex_count();
  auto append = [&](const void* data, std::size_t bytes) {
    const std::size_t at = buffer.data.size();
    buffer.data.resize(at + bytes);
    if (bytes) std::memcpy(buffer.data.data() + at, data, bytes);
    return at;
  };
  // one buffer view and one accessor per attribute
  auto attribute = [&](const void* data, std::size_t count, int type, int component, int target, std::size_t bytes) {
    tinygltf::BufferView view;
    view.buffer = 0;
    view.byteOffset = append(data, bytes);
    view.byteLength = bytes;
    view.target = target;
    model.bufferViews.push_back(view);
    tinygltf::Accessor acc;
    acc.bufferView = int(model.bufferViews.size() - 1);
    acc.componentType = component;
    acc.count = count;
    acc.type = type;
    model.accessors.push_back(acc);
    return int(model.accessors.size() - 1);
  };
  tinygltf::Primitive prim;
  prim.mode = TINYGLTF_MODE_TRIANGLES;
  const int pos = attribute(m.positions.data(), nv, TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                            TINYGLTF_TARGET_ARRAY_BUFFER, nv * sizeof(glm::vec3));
  glm::vec3 lo(0.0f), hi(0.0f);
  if (nv) {
    lo = hi = m.positions[0];
    for (const glm::vec3& p : m.positions) { lo = glm::min(lo, p); hi = glm::max(hi, p); }
  }
  model.accessors[std::size_t(pos)].minValues = {lo.x, lo.y, lo.z};
  model.accessors[std::size_t(pos)].maxValues = {hi.x, hi.y, hi.z};
  prim.attributes["POSITION"] = pos;
  prim.attributes["NORMAL"] = attribute(m.normals.data(), nv, TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                        TINYGLTF_TARGET_ARRAY_BUFFER, nv * sizeof(glm::vec3));
  prim.attributes["COLOR_0"] = attribute(m.colours.data(), nv, TINYGLTF_TYPE_VEC3, TINYGLTF_COMPONENT_TYPE_FLOAT,
                                         TINYGLTF_TARGET_ARRAY_BUFFER, nv * sizeof(glm::vec3));
  prim.indices = attribute(m.indices.data(), m.indices.size(), TINYGLTF_TYPE_SCALAR, TINYGLTF_COMPONENT_TYPE_UNSIGNED_INT,
                           TINYGLTF_TARGET_ELEMENT_ARRAY_BUFFER, m.indices.size() * sizeof(std::uint32_t));
  model.buffers.push_back(std::move(buffer));
  tinygltf::Mesh mesh;
  mesh.name = "clay";
  mesh.primitives.push_back(prim);
  model.meshes.push_back(mesh);
  tinygltf::Node node;
  node.mesh = 0;
  node.name = "clay";
  model.nodes.push_back(node);
  tinygltf::Scene scene;
  scene.nodes.push_back(0);
  model.scenes.push_back(scene);
  model.defaultScene = 0;
  tinygltf::TinyGLTF gltf;
  return gltf.WriteGltfSceneToStream(&model, out, false, true);
}

}  // namespace

std::optional<MeshFormat> mesh_format_of(const std::string& path) {
  std::string ext = std::filesystem::path(path).extension().string();
  std::transform(ext.begin(), ext.end(), ext.begin(), [](unsigned char c) { return char(std::tolower(c)); });
  if (ext == ".ply") return MeshFormat::Ply;
  if (ext == ".obj") return MeshFormat::Obj;
  if (ext == ".stl") return MeshFormat::Stl;
  if (ext == ".glb") return MeshFormat::Glb;
  return std::nullopt;
}

std::string write_mesh(const SurfaceMesh& m, const std::string& path, MeshFormat format) {
  switch (format) {
    case MeshFormat::Ply: return atomic_write(path, [&](std::ostream& o) { return write_ply(m, o); });
    case MeshFormat::Obj: return atomic_write(path, [&](std::ostream& o) { return write_obj(m, o); });
    case MeshFormat::Stl: return atomic_write(path, [&](std::ostream& o) { return write_stl(m, o); });
    case MeshFormat::Glb: return atomic_write(path, [&](std::ostream& o) { return write_glb(m, o); });
  }
  return "unknown mesh format";
}

}  // namespace vclay
