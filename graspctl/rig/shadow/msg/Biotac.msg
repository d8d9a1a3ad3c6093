int16 pac0
int16 pac1
int16[] pac
int16 pdc
int16 tac
int16 tdc
int16[] electrodes
