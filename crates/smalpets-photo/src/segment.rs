//! Foreground segmentation without trained weights (GrabCut-style).
