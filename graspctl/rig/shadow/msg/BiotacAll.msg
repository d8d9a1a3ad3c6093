Header header
Biotac[5] tactiles
