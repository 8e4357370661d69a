"""The frame rate everything runs at: the paper's 10 fps, one distance sample per frame."""

FPS = 10
FRAME_S = 1.0 / FPS
