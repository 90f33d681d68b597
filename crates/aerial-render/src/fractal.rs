//! Musgrave fractals (fBm, ridged and hybrid multifractals) over gradient noise.
