%%%
  VERSION:1
  LANGUAGE:ENGLISH
%%%

MODULE Module1
    ! Written for abscomp's tests in the style of a RobotStudio export,
    ! with Path_10 inlined into main (the inline-subprograms option).
    CONST jointtarget jpos10:=[[0,-10,10,0,45,0],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    CONST jointtarget jpos20:=[[35,15,5,0,55,35],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    CONST jointtarget jpos30:=[[35,25,10,0,40,35],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    CONST jointtarget jpos40:=[[-20,15,5,10,55,-20],[9E+09,9E+09,9E+09,9E+09,9E+09,9E+09]];
    TASK PERS tooldata tGlue:=[TRUE,[[0,0,150],[1,0,0,0]],[0.8,[0,0,60],[1,0,0,0],0,0,0]];

    PROC main()
        TPErase;
        ConfJ \Off;
        ConfL \Off;
        AccSet 70, 70 \FinePointRamp:=50;
        VelSet 80, 800;
        SetGO goRecipe, 3;
        WaitDO doReady, 1 \MaxTime:=2;
        MoveAbsJ jpos10,v500,z50,tGlue\WObj:=wobj0;
        WaitDI diDoorClosed, high;
        MoveAbsJ jpos20,v500,z10,tGlue\WObj:=wobj0;
        MoveAbsJ jpos30,v100,fine,tGlue\WObj:=wobj0;
        SetDO \SDelay:=0.1, doGlue, 1;
        SetAO aoFlow, 2.5;
        WaitTime 0.5;
        MoveAbsJ jpos40,v100,fine,tGlue\WObj:=wobj0;
        Set doGlue;
        Reset doGlue;
        PulseDO \PLength:=0.3, doMarker;
        SetAO aoFlow, 0;
        SingArea \Off;
        MoveAbsJ jpos10,v500,z50,tGlue\WObj:=wobj0;
        ErrWrite \I, "Glue cell", "Cycle done";
        TPWrite "Cycle done, recipe" \Num:=3;
    ENDPROC
ENDMODULE
