// benches/peers/pcl_fast_mesh.cpp: PCL's pcl::OrganizedFastMesh on an organized point cloud, as
// benches/compare times it against orgmesh: load a binary PCD (width = scan columns, height = scan
// rows), triangulate the grid, save the mesh (binary STL through PCL's VTK writer, or binary PLY
// through PCL's own writer). The whole process is timed from outside; the phase times printed here
// (one JSON object on standard output) say where the time goes.
//
// Usage: pcl_fast_mesh IN.pcd OUT.stl|OUT.ply TYPE VX VY VZ
//   TYPE: adaptive (TRIANGLE_ADAPTIVE_CUT), right (TRIANGLE_RIGHT_CUT), left (TRIANGLE_LEFT_CUT)
//         or quad (QUAD_MESH; PLY only, STL holds triangles)
//   VX VY VZ: the viewpoint of the shadow test (a face whose edge is within 12.5° of the ray from the
//         viewpoint is dropped); benches/compare passes the point on the axis at mid-height.
// Exit codes: 0 written, 1 usage error, 2 unreadable or unorganized input, 3 save failed.
#include <pcl/io/pcd_io.h>
#include <pcl/io/ply_io.h>
#include <pcl/io/vtk_lib_io.h>
#include <pcl/point_types.h>
#include <pcl/surface/organized_fast_mesh.h>

#include <chrono>
#include <cstdio>
#include <cstdlib>
#include <string>

namespace {
double seconds_since(std::chrono::steady_clock::time_point t0) {
  return std::chrono::duration<double>(std::chrono::steady_clock::now() - t0).count();
}
bool ends_with(const std::string& s, const std::string& tail) {
  return s.size() >= tail.size() && s.compare(s.size() - tail.size(), tail.size(), tail) == 0;
}
}  // namespace

int main(int argc, char** argv) {
  if (argc != 7) {
    std::fprintf(stderr, "usage: %s IN.pcd OUT.stl|OUT.ply adaptive|right|left|quad VX VY VZ\n", argv[0]);
    return 1;
  }
  const std::string in = argv[1], out = argv[2], type = argv[3];
  using Mesher = pcl::OrganizedFastMesh<pcl::PointXYZ>;
  Mesher::TriangulationType tt;
  if (type == "adaptive") tt = Mesher::TRIANGLE_ADAPTIVE_CUT;
  else if (type == "right") tt = Mesher::TRIANGLE_RIGHT_CUT;
  else if (type == "left") tt = Mesher::TRIANGLE_LEFT_CUT;
  else if (type == "quad") tt = Mesher::QUAD_MESH;
  else {
    std::fprintf(stderr, "unknown triangulation type %s\n", type.c_str());
    return 1;
  }
  const bool stl = ends_with(out, ".stl");
  if (!stl && !ends_with(out, ".ply")) {
    std::fprintf(stderr, "output %s: not .stl or .ply\n", out.c_str());
    return 1;
  }
  if (stl && tt == Mesher::QUAD_MESH) {
    std::fprintf(stderr, "quad meshes cannot be written as STL\n");
    return 1;
  }
  const Eigen::Vector3f viewpoint(std::strtof(argv[4], nullptr), std::strtof(argv[5], nullptr), std::strtof(argv[6], nullptr));

  const auto t0 = std::chrono::steady_clock::now();
  pcl::PointCloud<pcl::PointXYZ>::Ptr cloud(new pcl::PointCloud<pcl::PointXYZ>);
  if (pcl::io::loadPCDFile<pcl::PointXYZ>(in, *cloud) != 0) {
    std::fprintf(stderr, "%s: cannot read\n", in.c_str());
    return 2;
  }
  if (!cloud->isOrganized()) {
    std::fprintf(stderr, "%s: not an organized cloud (height 1)\n", in.c_str());
    return 2;
  }
  const double load_s = seconds_since(t0);

  const auto t1 = std::chrono::steady_clock::now();
  Mesher mesher;
  mesher.setInputCloud(cloud);
  mesher.setTriangulationType(tt);
  mesher.setTrianglePixelSize(1);
  mesher.setViewpoint(viewpoint);
  pcl::PolygonMesh mesh;
  mesher.reconstruct(mesh);
  const double mesh_s = seconds_since(t1);

  const auto t2 = std::chrono::steady_clock::now();
  const int rc = stl ? (pcl::io::savePolygonFileSTL(out, mesh, true) ? 0 : -1) : pcl::io::savePLYFileBinary(out, mesh);
  const double save_s = seconds_since(t2);
  if (rc != 0) {
    std::fprintf(stderr, "%s: save failed\n", out.c_str());
    return 3;
  }
  std::printf("{\"points\": %zu, \"width\": %u, \"height\": %u, \"polygons\": %zu, \"load_s\": %.6f, \"mesh_s\": %.6f, \"save_s\": %.6f}\n",
              cloud->size(), cloud->width, cloud->height, mesh.polygons.size(), load_s, mesh_s, save_s);
  return 0;
}
