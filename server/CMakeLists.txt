# motionprior server (filled in below)
