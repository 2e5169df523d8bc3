# motionprior client
