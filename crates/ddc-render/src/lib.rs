//! Framework-free rendering: CPU rasterizer, distance transforms, boundary vertices,
//! spherical-harmonics shading, and the image metrics (IoU, MSE, SSIM).
