//! Fractal terrain: a heightfield with a min–max quadtree.
