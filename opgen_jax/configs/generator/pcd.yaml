# generator=pcd: The input frames' RGB-D point cloud, outliers removed, splatted at the queries (generator.pcd.*).
generator: pcd
